# Ridgeline service image.
#   docker build -f docker/Dockerfile -t ridgeline .
#   docker run -p 8080:8080 -v ridgeline-data:/data \
#     -e RIDGELINE_API_KEYS="$(openssl rand -hex 32)" ridgeline
# Without API keys the server refuses to listen on 0.0.0.0 (set
# RIDGELINE_ALLOW_UNAUTHENTICATED=true only behind a gateway that authenticates).

# ---- build ----------------------------------------------------------------
FROM rust:1.95-bookworm AS builder
WORKDIR /build

# Dependencies first, against stub sources: this layer is rebuilt only when
# Cargo.toml or Cargo.lock change, not on every source edit.
COPY Cargo.toml Cargo.lock ./
RUN mkdir -p src benches \
 && echo 'fn main() {}' > src/main.rs \
 && touch src/lib.rs \
 && echo 'fn main() {}' > benches/objective.rs \
 && echo 'fn main() {}' > benches/jobs.rs \
 && cargo build --release --locked \
 && rm -rf src benches

COPY src src
COPY benches benches
# COPY keeps the sources' timestamps, which may be older than the stub
# build's: touch them so cargo rebuilds the crate itself.
# The release profile keeps line tables (backtraces of a local build name
# lines); the image drops all debug info, about three quarters of the
# binary, and keeps the symbol table so a backtrace still names functions.
RUN touch src/main.rs src/lib.rs \
 && cargo build --release --locked \
 && strip --strip-debug -o /usr/local/bin/ridgeline target/release/ridgeline

# ---- runtime --------------------------------------------------------------
FROM debian:bookworm-slim
# CA certificates for https webhook deliveries; nothing else is needed
# (the HEALTHCHECK uses `ridgeline healthcheck`, not curl).
RUN apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 ridgeline \
 && useradd --system --uid 10001 --gid ridgeline --home-dir /data --shell /usr/sbin/nologin ridgeline \
 && mkdir -p /data \
 && chown ridgeline:ridgeline /data

COPY --from=builder /usr/local/bin/ridgeline /usr/local/bin/ridgeline

ENV RIDGELINE_BIND=0.0.0.0:8080 \
    RIDGELINE_STORE=sqlite \
    RIDGELINE_DATABASE=/data/ridgeline.db \
    RIDGELINE_SHUTDOWN_GRACE_SECONDS=20 \
    RIDGELINE_LOG_FORMAT=json

VOLUME ["/data"]
WORKDIR /data
USER 10001:10001
EXPOSE 8080

HEALTHCHECK --interval=15s --timeout=5s --start-period=10s --retries=3 \
  CMD ["ridgeline", "healthcheck", "--timeout-seconds", "3"]

# SIGTERM starts a graceful shutdown (see RIDGELINE_SHUTDOWN_GRACE_SECONDS).
STOPSIGNAL SIGTERM
ENTRYPOINT ["ridgeline"]
CMD ["serve"]
