# Every node in its own container, the way they would sit on several hosts:
#   docker compose -f docker/docker-compose.yml up --build
# The launcher waits for all five nodes (`--manual`), which join it over
# zenoh with docker/zenoh/peer.json5; results land in ./out.
services:
  launcher:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["run", "config/scenarios/unrep-full.toml", "--out", "/out", "--run-id", "compose",
              "--zenoh", "zenoh/launcher.json5", "--manual", "plant,disturbance,sensor,controller,recorder"]
    volumes: ["../out:/out"]
  plant:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["node", "plant", "--run-id", "compose", "--zenoh", "zenoh/peer.json5"]
  disturbance:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["node", "disturbance", "--run-id", "compose", "--zenoh", "zenoh/peer.json5"]
  sensor:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["node", "sensor", "--run-id", "compose", "--zenoh", "zenoh/peer.json5"]
  controller:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["node", "controller", "--run-id", "compose", "--zenoh", "zenoh/peer.json5"]
  recorder:
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["node", "recorder", "--run-id", "compose", "--zenoh", "zenoh/peer.json5", "--mcap", "/out/run.mcap"]
    volumes: ["../out:/out"]
