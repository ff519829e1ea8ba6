"""Configuration, database and security foundations shared by every domain."""
