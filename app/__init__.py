"""chamberlab service: the FastAPI application, its domains and the command line."""
