# Two routers, the world and five AUVs, each in its own container, talking over Zenoh
# (the multi-host layout on one Docker network; tests/test_netns_*.py run the same layout
# as network namespaces, and tests/test_compose.py holds this file to it):
# - every node connects to both routers and to the nodes before it in this file (each
#   listens on its own address), as `swarm launch` does: every pair of running nodes is
#   linked directly, dialled from one end only (Zenoh redials what it dialled; with both
#   ends dialling, a cut longer than the link lease can leave a pair that never hears
#   each other again), and the routers let nodes and tools outside the list join;
# - mutual TLS on every link: certificates from one swarm CA (`swarm tls certs`);
# - transport authentication (--zenoh-auth) and an HMAC tag on every message, both
#   from the one key in swarm.env (README, "Security model").
# Docker is NOT needed for the default: `swarm launch` runs the same swarm locally.
#
#   python3 -c "import secrets; print('SWARM_KEY=' + secrets.token_hex(32))" > swarm.env
#   chmod 600 swarm.env                               # the swarm's key: make it once
#   swarm tls certs --names router1,router2,world,auv1,auv2,auv3,auv4,auv5
#   sudo chown -R 10001 certs                         # readable by the image's user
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
    - router1
    - router2

services:
  router1:
    <<: *node
    depends_on: []
    command: ["router", "--listen", "tls/0.0.0.0:7447",
              "--tls", "/app/certs/self", "--zenoh-auth"]
    volumes:
      - ./certs/router1:/app/certs/self:ro
    ports:
      - "7447:7447"     # lets nodes/CLI on the host join through a router

  router2:
    <<: *node
    depends_on: []
    command: ["router", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/router1:7447",
              "--tls", "/app/certs/self", "--zenoh-auth"]
    volumes:
      - ./certs/router2:/app/certs/self:ro
    ports:
      - "7449:7447"

  world:
    <<: *node
    command:
      - node
      - world
      - ${SCENARIO:-configs/table1.toml}
      - --swarm
      - compose
      - --connect
      - tls/router1:7447
      - --connect
      - tls/router2:7447
      - --listen        # each node also listens (own container, own address); the AUVs
      - tls/0.0.0.0:7448  # dial the world and the AUVs before them: a whole mesh
      - --tls
      - /app/certs/self
      - --zenoh-auth    # transports only with the swarm's credentials (from SWARM_KEY)
      - --rerun
      - ${RERUN:-web}   # or save:/app/recordings/compose.rrd (volume below), or off
      - --speed
      - ${SPEED:-1}
    ports:
      - "9090:9090"     # Rerun web viewer
      - "9876:9876"     # Rerun gRPC stream the web viewer connects to
    volumes:
      - ./certs/world:/app/certs/self:ro
      # a named volume: created writable for the image's non-root user (a bind mount
      # would be root-owned); fetch a saved file with
      #   docker compose cp world:/app/recordings/compose.rrd .
      - recordings:/app/recordings

  auv1:
    <<: *node
    command: ["node", "auv", "--id", "1", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tls/router1:7447", "--connect", "tls/router2:7447",
              "--connect", "tls/world:7448",
              "--listen", "tls/0.0.0.0:7448", "--tls", "/app/certs/self", "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
    volumes:
      - ./certs/auv1:/app/certs/self:ro

  auv2:
    <<: *node
    command: ["node", "auv", "--id", "2", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tls/router1:7447", "--connect", "tls/router2:7447",
              "--connect", "tls/world:7448", "--connect", "tls/auv1:7448",
              "--listen", "tls/0.0.0.0:7448", "--tls", "/app/certs/self", "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
    volumes:
      - ./certs/auv2:/app/certs/self:ro

  auv3:
    <<: *node
    command: ["node", "auv", "--id", "3", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tls/router1:7447", "--connect", "tls/router2:7447",
              "--connect", "tls/world:7448", "--connect", "tls/auv1:7448", "--connect", "tls/auv2:7448",
              "--listen", "tls/0.0.0.0:7448", "--tls", "/app/certs/self", "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
    volumes:
      - ./certs/auv3:/app/certs/self:ro

  auv4:
    <<: *node
    command: ["node", "auv", "--id", "4", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tls/router1:7447", "--connect", "tls/router2:7447",
              "--connect", "tls/world:7448", "--connect", "tls/auv1:7448", "--connect", "tls/auv2:7448", "--connect", "tls/auv3:7448",
              "--listen", "tls/0.0.0.0:7448", "--tls", "/app/certs/self", "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
    volumes:
      - ./certs/auv4:/app/certs/self:ro

  auv5:
    <<: *node
    command: ["node", "auv", "--id", "5", "${SCENARIO:-configs/table1.toml}",
              "--swarm", "compose", "--connect", "tls/router1:7447", "--connect", "tls/router2:7447",
              "--connect", "tls/world:7448", "--connect", "tls/auv1:7448", "--connect", "tls/auv2:7448", "--connect", "tls/auv3:7448", "--connect", "tls/auv4:7448",
              "--listen", "tls/0.0.0.0:7448", "--tls", "/app/certs/self", "--zenoh-auth", "--plans",
              "--speed", "${SPEED:-1}"]
    volumes:
      - ./certs/auv5:/app/certs/self:ro

volumes:
  recordings:
