# docker compose -f docker/compose.yaml up
# The database and media live on the `chronograph-data` volume. Run commands in the same
# container, against the same database:
#   docker compose -f docker/compose.yaml exec chronograph chronograph --config /etc/chronograph/config.toml import /bundles/mybench
#   docker compose -f docker/compose.yaml exec chronograph chronograph --config /etc/chronograph/config.toml team create my-lab
services:
  chronograph:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "8080:8080"
      - "50051:50051"
    environment:
      CHRONOGRAPH__QUOTAS__EVAL_PER_DAY: "5"
      CHRONOGRAPH__QUOTAS__EVAL_TOTAL: "100"
      # CHRONOGRAPH__ADMIN__TOKEN: "set-a-long-random-secret"
    volumes:
      - chronograph-data:/var/lib/chronograph
      - ./bundles:/bundles:ro
    restart: unless-stopped
volumes:
  chronograph-data:
