# The chamberlab service image: the API (`chamberlab serve`), the worker
# (`chamberlab worker`) and the one-shot migration (`chamberlab migrate`).
FROM python:3.11-slim

# Everything the service writes goes under /data (the code directory is
# read-only to the service user), also the embedded SQLite database of a bare
# `docker run`; docker-compose.yml sets PostgreSQL and Redis instead.
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    CHAMBERLAB_DATA_DIR=/data \
    CHAMBERLAB_DATABASE_URL=sqlite:////data/chamberlab.db

# DejaVu Sans: the PDF reports print every name, μ and exponents as they are.
RUN apt-get update && apt-get install -y --no-install-recommends fonts-dejavu-core \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /srv/chamberlab
COPY . .
# Editable, so that the migrations are found beside the code they migrate.
RUN pip install -e . \
    && useradd --system --uid 10001 --home-dir /srv/chamberlab chamberlab \
    && mkdir -p /data \
    && chown chamberlab /data

USER chamberlab
VOLUME ["/data"]
EXPOSE 8000

CMD ["chamberlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
