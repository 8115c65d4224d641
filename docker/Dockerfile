# unrep in a container, built from the repository root:
#   docker build -f docker/Dockerfile -t unrep:dev .
# or with everything else, docker compose -f docker/compose.yaml up --build.
# (Not run by this project's CI: its machines have no Docker engine;
# tests/compose.rs keeps this file and compose.yaml in step with the CLI.)
FROM rust:1.95-slim AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin unrep

FROM debian:bookworm-slim
COPY --from=build /src/target/release/unrep /usr/local/bin/unrep
COPY config /opt/unrep/config
WORKDIR /opt/unrep
ENTRYPOINT ["unrep"]
CMD ["--help"]
