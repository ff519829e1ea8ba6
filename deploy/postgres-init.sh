#!/bin/sh
# First start of the PostgreSQL volume (docker-entrypoint-initdb.d): two roles, neither a
# superuser. chamberlab_owner owns the database and its tables and runs the migrations;
# chamberlab is the service's runtime role, granted by the migrations only what it needs
# (on audit_event: SELECT and INSERT). The superuser stays with the postgres container.
set -eu
psql -v ON_ERROR_STOP=1 --username "$POSTGRES_USER" --dbname "$POSTGRES_DB" \
     -v owner_password="$CHAMBERLAB_DB_OWNER_PASSWORD" \
     -v runtime_password="$CHAMBERLAB_DB_PASSWORD" <<'SQL'
CREATE ROLE chamberlab_owner LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE PASSWORD :'owner_password';
CREATE ROLE chamberlab LOGIN NOSUPERUSER NOCREATEDB NOCREATEROLE PASSWORD :'runtime_password';
ALTER DATABASE chamberlab OWNER TO chamberlab_owner;
ALTER SCHEMA public OWNER TO chamberlab_owner;
REVOKE CREATE ON SCHEMA public FROM PUBLIC;
GRANT USAGE ON SCHEMA public TO chamberlab;
SQL
