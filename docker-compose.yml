# Production-like deployment: PostgreSQL, Redis, a one-shot migration, the API,
# an analysis worker and a simulation worker. Set CHAMBERLAB_SECRET_KEY and
# CHAMBERLAB_AUDIT_KEY (two different random keys), and CHAMBERLAB_DB_PASSWORD,
# CHAMBERLAB_DB_OWNER_PASSWORD and CHAMBERLAB_DB_ADMIN_PASSWORD (URL-safe characters) in
# the environment or in a .env file beside this file, then:  docker compose up -d --build
#
# Database roles (deploy/postgres-init.sh, on the volume's first start): the superuser
# stays inside the postgres container; chamberlab_owner owns the tables and runs only the
# migration; the API and the workers connect as chamberlab, which may read and add audit
# rows but never change, delete or truncate them.
name: chamberlab

x-chamberlab-env: &chamberlab-env
  CHAMBERLAB_ENV: production
  CHAMBERLAB_DATABASE_URL: postgresql+psycopg://chamberlab:${CHAMBERLAB_DB_PASSWORD:?set CHAMBERLAB_DB_PASSWORD}@postgres:5432/chamberlab
  CHAMBERLAB_REDIS_URL: redis://redis:6379/0
  CHAMBERLAB_DATA_DIR: /data
  CHAMBERLAB_SECRET_KEY: ${CHAMBERLAB_SECRET_KEY:?set CHAMBERLAB_SECRET_KEY (random, 128+ bits)}
  CHAMBERLAB_AUDIT_KEY: ${CHAMBERLAB_AUDIT_KEY:?set CHAMBERLAB_AUDIT_KEY (random, not the secret key)}

services:
  postgres:
    image: postgres:16
    environment:
      # The superuser: used by deploy/postgres-init.sh only, never by chamberlab.
      POSTGRES_USER: postgres
      POSTGRES_PASSWORD: ${CHAMBERLAB_DB_ADMIN_PASSWORD:?set CHAMBERLAB_DB_ADMIN_PASSWORD}
      POSTGRES_DB: chamberlab
      CHAMBERLAB_DB_OWNER_PASSWORD: ${CHAMBERLAB_DB_OWNER_PASSWORD:?set CHAMBERLAB_DB_OWNER_PASSWORD}
      CHAMBERLAB_DB_PASSWORD: ${CHAMBERLAB_DB_PASSWORD:?set CHAMBERLAB_DB_PASSWORD}
    volumes:
      - pgdata:/var/lib/postgresql/data
      - ./deploy/postgres-init.sh:/docker-entrypoint-initdb.d/10-chamberlab-roles.sh:ro
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U postgres -d chamberlab"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    # Persist the queue, so that queued analyses survive a Redis restart.
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 5s
      retries: 20
    restart: unless-stopped

  migrate:
    build: .
    image: chamberlab:latest
    command: ["chamberlab", "migrate"]
    environment:
      <<: *chamberlab-env
      # The owner role, for this one-shot service only: it grants the runtime role its rights.
      CHAMBERLAB_MIGRATION_DATABASE_URL: postgresql+psycopg://chamberlab_owner:${CHAMBERLAB_DB_OWNER_PASSWORD:?set CHAMBERLAB_DB_OWNER_PASSWORD}@postgres:5432/chamberlab
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  api:
    build: .
    image: chamberlab:latest
    command: ["chamberlab", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "2"]
    environment: *chamberlab-env
    ports:
      - "8000:8000"
    volumes:
      - rawdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/openapi.json', timeout=4)"
      interval: 10s
      timeout: 5s
      retries: 10
      start_period: 10s
    restart: unless-stopped

  worker:
    build: .
    image: chamberlab:latest
    # One worker runs the sweeper; add more with `--no-sweeper`.
    command: ["chamberlab", "worker", "--concurrency", "2"]
    environment: *chamberlab-env
    volumes:
      - rawdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A worker inspect ping --destination celery@$$HOSTNAME --timeout 5"]
      interval: 30s
      timeout: 15s
      retries: 5
      start_period: 20s
    restart: unless-stopped

  simulation-worker:
    build: .
    image: chamberlab:latest
    # Patient-specific simulations take minutes: their own worker, so analyses keep flowing.
    command: ["chamberlab", "worker", "--queue", "simulation", "--concurrency", "1", "--no-sweeper"]
    environment: *chamberlab-env
    volumes:
      - rawdata:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      redis:
        condition: service_healthy
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
  rawdata:
