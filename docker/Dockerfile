# chronograph: a multi-stage build. Build from the repository root:
#   docker build -f docker/Dockerfile -t chronograph .
# (No Docker engine runs on the project's own machines; this file is kept plain and is not
# exercised by CI.)

FROM rust:1.95-slim-bookworm AS build
# make: tikv-jemalloc-sys builds jemalloc, the binary's allocator, from its C sources.
RUN apt-get update \
 && apt-get install -y --no-install-recommends make \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src src
COPY crates crates
COPY proto proto
COPY static static
COPY migrations migrations
COPY benches benches
RUN cargo build --release --locked --bin chronograph

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/chronograph --create-home chronograph
COPY --from=build /src/target/release/chronograph /usr/local/bin/chronograph
COPY config.toml /etc/chronograph/config.toml

# Every setting can be overridden with CHRONOGRAPH__SECTION__KEY.
ENV CHRONOGRAPH__SERVER__HTTP_ADDR=0.0.0.0:8080 \
    CHRONOGRAPH__SERVER__GRPC_ADDR=0.0.0.0:50051 \
    CHRONOGRAPH__DATABASE__PATH=/var/lib/chronograph/chronograph.db \
    CHRONOGRAPH__MEDIA__ROOT=/var/lib/chronograph/media \
    CHRONOGRAPH__LOG__FORMAT=json

USER chronograph
WORKDIR /var/lib/chronograph
VOLUME ["/var/lib/chronograph"]
EXPOSE 8080 50051
HEALTHCHECK --interval=15s --timeout=3s --start-period=20s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/readyz || exit 1
ENTRYPOINT ["chronograph", "--config", "/etc/chronograph/config.toml"]
CMD ["serve"]
