"""Server-rendered pages: templates, CSRF, security headers, HTML error pages, static files."""
