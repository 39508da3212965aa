# syntax=docker/dockerfile:1
# Build from the repository root:  docker build -f docker/Dockerfile -t wetclutch .

FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked -p wetclutch \
 && install -D -m 0755 target/release/wetclutch /out/wetclutch

FROM debian:bookworm-slim
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 wetclutch \
 && useradd --system --uid 10001 --gid wetclutch --home-dir /data --shell /usr/sbin/nologin wetclutch \
 && mkdir -p /data \
 && chown wetclutch:wetclutch /data
COPY --from=build /out/wetclutch /usr/local/bin/wetclutch
USER wetclutch:wetclutch
WORKDIR /data
VOLUME ["/data"]
ENV WETCLUTCH_LISTEN=0.0.0.0:8080 \
    WETCLUTCH_DATABASE=sqlite:///data/wetclutch.db \
    WETCLUTCH_SHUTDOWN_GRACE_S=30
EXPOSE 8080
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/wetclutch"]
CMD ["serve"]
