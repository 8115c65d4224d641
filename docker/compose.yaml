# A distributed run with one container per process, the way they would sit on
# several hosts, all meeting at one zenoh router (README "Distributed runs",
# docker/README.md):
#   docker/image.sh                       # the image, with no registry (or: build: below)
#   podman-compose -f docker/compose.yaml up -d
#   podman wait docker_launcher_1 && podman-compose -f docker/compose.yaml down
# Results land in ./out/compose (summary, plots) and ./out/compose.mcap.
# To spread it over machines, run the router and some services on each host
# and point --connect at the router's address instead of tcp/router:7447.
# Secured variant: see docs/security.md (config/zenoh/secure/, quic/router:7447).
# Every command here must parse with the current CLI: tests/compose.rs.
# Secure by default: non-root (the image's uid 65532), every capability
# dropped, no privilege gain, a read-only root file system (a tmpfs /tmp),
# and an internal network (no NAT, no route out, nothing published). The
# results folder must be writable by uid 65532:
#   mkdir -p out && chown 65532:65532 out
x-secure: &secure
  user: "65532:65532"
  read_only: true
  tmpfs: [/tmp]
  cap_drop: [ALL]
  security_opt: ["no-new-privileges:true"]
x-unrep: &unrep
  <<: *secure
  image: unrep:dev
  init: true          # a signal reaches the node: stop takes milliseconds
  depends_on: [router]

networks:
  default:
    # Spread over several hosts, the router's network is not internal:
    # remove this there, and secure the router (docs/security.md).
    internal: true

services:
  router:
    <<: *secure
    image: unrep:dev
    init: true
    # Only here: with a Rust image at hand, `up --build` builds it once.
    build: { context: .., dockerfile: docker/Dockerfile }
    command: ["router", "--config", "config/zenoh/router.json5"]
  launcher:
    <<: *unrep
    command: ["run", "config/scenarios/unrep-full.toml", "--out", "/out/compose", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447", "--manual", "plant,disturbance,sensor,controller,recorder"]
    volumes: ["../out:/out"]
  plant:
    <<: *unrep
    restart: on-failure   # docker/README "A container killed mid-run"
    command: ["node", "plant", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447"]
  disturbance:
    <<: *unrep
    restart: on-failure   # docker/README "A container killed mid-run"
    command: ["node", "disturbance", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447"]
  sensor:
    <<: *unrep
    restart: on-failure   # docker/README "A container killed mid-run"
    command: ["node", "sensor", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447"]
  controller:
    <<: *unrep
    restart: on-failure   # docker/README "A container killed mid-run"
    command: ["node", "controller", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447"]
  recorder:
    <<: *unrep
    restart: on-failure   # docker/README "A container killed mid-run"
    command: ["node", "recorder", "--run-id", "compose", "--zenoh", "config/zenoh/client.json5", "--connect", "tcp/router:7447", "--mcap", "/out/compose.mcap"]
    volumes: ["../out:/out"]
