# unrep in a container: `docker build -f docker/Dockerfile -t unrep .` from the
# repository root. (Not exercised in this project's CI: its machines have no
# Docker engine.)
FROM rust:1.95-slim AS build
WORKDIR /src
COPY . .
RUN cargo build --release --bin unrep

FROM debian:bookworm-slim
COPY --from=build /src/target/release/unrep /usr/local/bin/unrep
COPY config /opt/unrep/config
COPY docker/zenoh /opt/unrep/zenoh
WORKDIR /opt/unrep
ENTRYPOINT ["unrep"]
CMD ["--help"]
