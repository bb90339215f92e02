# A thesis mission across containers: a Zenoh router, the clock (`floe run --external-all`,
# which writes the run directory: report, time series, events, bus log), the recorder
# (`floe service recorder`, which adds recording.rrd to it) and one container per service,
# every floe container in client mode against the router (client.json5, multicast off).
#
#   compose/build.sh                       # the image floe:latest (FROM scratch)
#   docker-compose -f compose/docker-compose.yml up
#
# Environment (all optional):
#   FLOE_SCENARIO  scenario path under scenarios/ (default thesis/uhi-general.toml)
#   FLOE_SESSION   bus session id (default compose); FLOE_RUN run directory name (default run)
#   FLOE_RUNS      host directory mounted at /runs (default ../runs, i.e. runs/ of the repo)
#   FLOE_IMAGE     image (default floe:latest); FLOE_UID / FLOE_GID user the containers run as
# The run directory lands in $FLOE_RUNS/$FLOE_RUN. Every container exits when the run ends,
# with the run's status, as `floe run` exits: 0 for a completed mission, 1 for an aborted or
# failed run (`docker-compose ps`); a killed container exits 137.
version: "3.7"

x-floe: &floe
  image: ${FLOE_IMAGE:-floe:latest}
  user: "${FLOE_UID:-0}:${FLOE_GID:-0}"
  restart: "no"
  depends_on: [router]

services:
  router:
    image: ${FLOE_IMAGE:-floe:latest}
    user: "${FLOE_UID:-0}:${FLOE_GID:-0}"
    restart: "no"
    command: ["router", "--config", "/etc/floe/router.json5",
              "--session", "${FLOE_SESSION:-compose}", "--join-timeout", "60"]

  run:
    <<: *floe
    command: ["run", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}", "--external-all",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--out", "/runs/${FLOE_RUN:-run}", "--quiet",
              "--join-timeout", "30", "--tick-timeout", "10"]
    volumes:
      - "${FLOE_RUNS:-../runs}:/runs"

  # The run's read-only recorder (an observer of the roster: it joins the lockstep, publishes
  # nothing): recording.rrd in the same run directory on the volume.
  recorder:
    <<: *floe
    command: ["service", "recorder", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--out", "/runs/${FLOE_RUN:-run}",
              "--join-timeout", "30", "--tick-timeout", "10"]
    volumes:
      - "${FLOE_RUNS:-../runs}:/runs"

  plant:
    <<: *floe
    command: ["service", "plant", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--join-timeout", "30", "--tick-timeout", "10"]

  sensors:
    <<: *floe
    command: ["service", "sensors", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--join-timeout", "30", "--tick-timeout", "10"]

  estimator:
    <<: *floe
    command: ["service", "estimator", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--join-timeout", "30", "--tick-timeout", "10"]

  controller:
    <<: *floe
    command: ["service", "controller", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--join-timeout", "30", "--tick-timeout", "10"]

  supervisor:
    <<: *floe
    command: ["service", "supervisor", "--exit-with-mission", "--scenario", "/scenarios/${FLOE_SCENARIO:-thesis/uhi-general.toml}",
              "--session", "${FLOE_SESSION:-compose}", "--zenoh-config", "/etc/floe/client.json5",
              "--join-timeout", "30", "--tick-timeout", "10"]
