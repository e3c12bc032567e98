# A router, the world and five AUVs, each in its own container, talking over Zenoh
# through the router (the multi-host layout on one Docker network): every node connects
# to the router and listens on its own address, so peers meet through it. Two layers of
# authentication, both from the one key in swarm.env: --zenoh-auth makes the router and
# every node open Zenoh transports only to sessions with the user and password derived
# from the key, and every message is HMAC-tagged with it (README, "Security model").
# Docker is NOT needed for the default: `swarm launch` runs the same swarm locally.
#
#   python3 -c "import secrets; print('SWARM_KEY=' + secrets.token_hex(32))" > swarm.env
#   chmod 600 swarm.env                               # the swarm's key: make it once
#   docker compose up --build --exit-code-from world   # run the mission; stops all at its end
#   open the URL the world prints (http://localhost:9090/?url=...) for the Rerun web viewer
#   docker compose kill auv2        # SIGKILL one AUV: watch the leader fail over
#   docker compose start auv2       # it comes back with its Raft state (term, vote, plan:
#                                   # kept in the container) and rejoins as a follower
#   docker compose pause auv3       # freeze one AUV (like SIGSTOP); `unpause` to resume
#   docker compose down
#
# Another scenario: SCENARIO=configs/table7.toml docker compose up ...

name: auv-swarm

x-node: &node
  build: .
  env_file:
    - swarm.env         # SWARM_KEY=<64 hex digits>: every node tags and checks messages with it
  image: auv-swarm:local
  init: true            # forward signals and reap children
  restart: "no"
  stop_grace_period: 5s
  depends_on:
    - router

services:
  router:
    <<: *node
    depends_on: []
    command: ["router", "--listen", "tcp/0.0.0.0:7447", "--zenoh-auth"]
    ports:
      - "7447:7447"     # lets nodes/CLI on the host join through the router

  world:
    <<: *node
    command:
      - node
      - world
      - ${SCENARIO:-configs/table1.toml}
      - --swarm
      - compose
      - --connect
      - tcp/router:7447
      - --listen        # each node also listens (own container, own address): peers
      - tcp/0.0.0.0:7448  # learn each other through the router and link directly
      - --zenoh-auth    # transports only with the swarm's credentials (from SWARM_KEY)
      - --rerun
      - ${RERUN:-web}   # or save:/app/recordings/compose.rrd (volume below), or off
      - --speed
      - ${SPEED:-1}
    ports:
      - "9090:9090"     # Rerun web viewer
      - "9876:9876"     # Rerun gRPC stream the web viewer connects to
    volumes:
      # a named volume: created writable for the image's non-root user (a bind mount
      # would be root-owned); fetch a saved file with
      #   docker compose cp world:/app/recordings/compose.rrd .
      - recordings:/app/recordings

  auv1:
    <<: *node
    command: ["node", "auv", "--id", "1", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tcp/router:7447", "--listen", "tcp/0.0.0.0:7448",
              "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
  auv2:
    <<: *node
    command: ["node", "auv", "--id", "2", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tcp/router:7447", "--listen", "tcp/0.0.0.0:7448",
              "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
  auv3:
    <<: *node
    command: ["node", "auv", "--id", "3", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tcp/router:7447", "--listen", "tcp/0.0.0.0:7448",
              "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
  auv4:
    <<: *node
    command: ["node", "auv", "--id", "4", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tcp/router:7447", "--listen", "tcp/0.0.0.0:7448",
              "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
  auv5:
    <<: *node
    command: ["node", "auv", "--id", "5", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tcp/router:7447", "--listen", "tcp/0.0.0.0:7448",
              "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]

volumes:
  recordings:
