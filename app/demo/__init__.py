"""The demo clinic the embedded mode starts with: users, patients, visits, recordings."""
