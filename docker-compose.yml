# Robobarista on PostgreSQL:  ROBOBARISTA_SECRET_KEY=$(openssl rand -hex 32) docker compose up
#
# db   PostgreSQL with a health check; its data lives in the `pgdata` volume.
# api  waits until the database is healthy, migrates it (alembic upgrade head), optionally
#      seeds the synthetic demo dataset (ROBOBARISTA_SEED_DEMO=1), then serves on :8000.
# A retraining worker (nightly DTW-MT cleaning, training, checkpoint publishing) joins this
# file as a third service when the retraining job exists; it shares the `data` volume.
name: robobarista

services:
  db:
    image: postgres:16-alpine
    restart: unless-stopped
    environment:
      POSTGRES_USER: robobarista
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:-robobarista}
      POSTGRES_DB: robobarista
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U robobarista -d robobarista"]
      interval: 5s
      timeout: 5s
      retries: 20
      start_period: 10s

  api:
    build:
      context: .
      dockerfile: Dockerfile
    image: robobarista:latest
    restart: unless-stopped
    depends_on:
      db:
        condition: service_healthy
    environment:
      ROBOBARISTA_ENV: production
      ROBOBARISTA_DATABASE_URL: postgresql+psycopg://robobarista:${POSTGRES_PASSWORD:-robobarista}@db:5432/robobarista
      ROBOBARISTA_DATA_DIR: /data
      ROBOBARISTA_SECRET_KEY: ${ROBOBARISTA_SECRET_KEY:?set ROBOBARISTA_SECRET_KEY to a random string of 32+ characters}
      ROBOBARISTA_SEED_DEMO: ${ROBOBARISTA_SEED_DEMO:-0}
    command:
      - sh
      - -c
      - >-
        robobarista db upgrade
        && if [ "$${ROBOBARISTA_SEED_DEMO}" = "1" ]; then robobarista demo --if-empty; fi
        && exec robobarista serve --host 0.0.0.0 --port 8000
    ports:
      - "${ROBOBARISTA_PORT:-8000}:8000"
    volumes:
      - data:/data
    healthcheck:
      test:
        - CMD
        - python
        - -c
        - "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"
      interval: 10s
      timeout: 5s
      retries: 5
      start_period: 60s

volumes:
  pgdata:
  data:
