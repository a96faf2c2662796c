# Robobarista service image: the API, the crowd editor bundle and the `robobarista` CLI.
#
#   docker build -t robobarista .
#   docker compose up          (see docker-compose.yml: PostgreSQL + migrations + API)
#
# torch is installed FIRST and pinned, from the CPU wheel index, so that pip never pulls the
# multi-GB CUDA build that PyPI's default Linux wheel would be; pyproject.toml only states a
# range (torch>=2.6). Override TORCH_INDEX_URL (e.g. https://download.pytorch.org/whl/cu126)
# for a GPU image, or point it at PyPI's simple index to use pip's default.

# --- stage 1: the web client (TypeScript + three.js, built by Vite into webclient/dist) ------
FROM node:20-slim AS webclient
WORKDIR /build/webclient
COPY webclient/package.json webclient/package-lock.json ./
RUN npm ci --no-audit --no-fund --loglevel=error
COPY webclient/ ./
RUN npm run build

# --- stage 2: the Python service ------------------------------------------------------------
FROM python:3.11-slim AS service
ARG TORCH_VERSION=2.13.0
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    ROBOBARISTA_DATA_DIR=/data \
    ROBOBARISTA_HOST=0.0.0.0 \
    ROBOBARISTA_PORT=8000

RUN pip install --index-url "${TORCH_INDEX_URL}" "torch==${TORCH_VERSION}"

WORKDIR /srv/robobarista
# Dependencies first (a layer that survives source edits), then the source tree. The install
# is editable so that migrations/ and webclient/dist are found next to the packages.
COPY pyproject.toml README.md ./
COPY app/ app/
COPY ml/ ml/
RUN pip install -e .
COPY alembic.ini ./
COPY migrations/ migrations/
COPY --from=webclient /build/webclient/dist webclient/dist

RUN useradd --create-home --uid 10001 robobarista \
    && mkdir -p /data && chown robobarista /data
USER robobarista
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=10s --timeout=5s --start-period=30s --retries=5 \
    CMD python -c "import urllib.request,sys; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/healthz', timeout=4).status != 200)"

# Migrate to head, then serve (start-up migrates too; doing it first makes failures obvious).
CMD ["sh", "-c", "robobarista db upgrade && exec robobarista serve"]
