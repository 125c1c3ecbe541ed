# Several servers on one PostgreSQL database behind a load balancer
# (docs/operations.md § PostgreSQL: one deployment, many servers):
#   POSTGRES_PASSWORD=choose-one docker compose -f docker/compose.postgres.yaml up
# (two servers, `deploy.replicas`; `--scale chronograph=N` runs N)
# nginx answers on 8080 (HTTP: API and page) and 50051 (gRPC), balancing per request over the
# chronograph servers. Every server writes: quotas, idempotency keys and board generations are
# kept in PostgreSQL's transactions. Media (imported frames and images) are on one volume that
# every server mounts. Commands run in any server's container:
#   docker compose -f docker/compose.postgres.yaml exec chronograph chronograph --config /etc/chronograph/config.toml team create my-lab
# Bundles to import go in docker/bundles/ (mounted read-only at /bundles):
#   docker compose -f docker/compose.postgres.yaml exec chronograph chronograph --config /etc/chronograph/config.toml import /bundles/mybench
# A POSTGRES_PASSWORD with @ : / or % in it must be percent-encoded where it is used in the URL
# below; choose one of letters and digits.
# Moving an existing SQLite deployment here: docs/operations.md § Moving between stores.
services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: chronograph
      POSTGRES_DB: chronograph
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD}
    volumes:
      - chronograph-postgres:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U chronograph -d chronograph"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped
  chronograph:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on:
      postgres:
        condition: service_healthy
    environment:
      CHRONOGRAPH__DATABASE__URL: postgres://chronograph:${POSTGRES_PASSWORD}@postgres:5432/chronograph
      CHRONOGRAPH__QUOTAS__EVAL_PER_DAY: "5"
      CHRONOGRAPH__QUOTAS__EVAL_TOTAL: "100"
      # CHRONOGRAPH__ADMIN__TOKEN: "set-a-long-random-secret"
    volumes:
      # The media root: shared by every server (file locks guard imports in progress).
      - chronograph-media:/var/lib/chronograph
      - ./bundles:/bundles:ro
    deploy:
      replicas: 2
    restart: unless-stopped
  balancer:
    image: nginx:1.27-bookworm
    depends_on:
      - chronograph
    ports:
      - "8080:8080"
      - "50051:50051"
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    restart: unless-stopped
volumes:
  chronograph-postgres:
  chronograph-media:
