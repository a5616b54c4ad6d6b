# The fluentpick nodes as containers, one service per node (docs/LAB.md).
#
#   docker compose -f docker/compose.yaml --profile sim --profile record up     # simulator
#   docker compose -f docker/compose.yaml --profile robot --profile teach up    # the real Panda
#
# The attractor, the frame switcher and the gripper scheduler always run; profiles add the rest:
#   sim     the shim on the built-in simulator      robot   the shim on the Panda (franka backend)
#   teach   the joystick teacher with the pad       script  the joystick teacher on a script
#   record  every session into $FLUENTPICK_LOGS      spy     lcm-spy on the host's X display
#   view    the Foxglove bridge on port 8765 (docs/FOXGLOVE.md)
# Run one shim (sim or robot) and one teacher (teach or script) at a time.
#
# Every service uses the host's network: LCM multicast does not cross Docker's bridges, and the
# URL's ttl decides whether it leaves the machine.

name: fluentpick

x-node: &node
  image: ${FLUENTPICK_IMAGE:-fluentpick:latest}
  network_mode: host
  user: "${FLUENTPICK_UID:-10001}:${FLUENTPICK_GID:-10001}"
  environment:
    LCM_DEFAULT_URL: ${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}
    RUST_LOG: ${RUST_LOG:-info}
  volumes:
    - ${FLUENTPICK_CONFIG_DIR:-../config}:/fluentpick/config:ro
  # The nodes stop cleanly on SIGTERM (the shim holds the robot, the recorder closes its log).
  stop_grace_period: 10s
  # A node that fails is started again; one that was stopped stays stopped.
  restart: on-failure:5

services:
  franka-shim:
    <<: *node
    profiles: [sim]
    command: [run, franka-shim, --config, config/franka-shim.toml]

  franka-shim-robot:
    <<: *node
    profiles: [robot]
    command:
      - run
      - franka-shim
      - --config
      - config/franka-shim.toml
      - --set
      - backend="franka"
      - --set
      - franka.address="${FRANKA_ADDRESS:-172.16.0.2}"
    # The 1 kHz control loop runs under SCHED_FIFO with locked memory, as Franka's own
    # container set-ups do; the host needs a PREEMPT_RT kernel (docs/LAB.md, "The robot PC").
    cap_add: [SYS_NICE]
    ulimits:
      rtprio: 99
      rttime: -1
      memlock: 8428281856

  attractor:
    <<: *node
    command: [run, attractor, --config, config/attractor.toml]
    volumes:
      - ${FLUENTPICK_CONFIG_DIR:-../config}:/fluentpick/config:ro
      - ${FLUENTPICK_POLICIES:-./policies}:/fluentpick/out/policies

  frame-switcher:
    <<: *node
    command: [run, frame-switcher, --config, config/frame-switcher.toml]

  gripper-scheduler:
    <<: *node
    command: [run, gripper-scheduler, --config, config/gripper-scheduler.toml]

  joystick-teacher:
    <<: *node
    profiles: [teach]
    command: [run, joystick-teacher, --config, config/joystick-teacher.toml, --set, status_line=false]
    volumes:
      - ${FLUENTPICK_CONFIG_DIR:-../config}:/fluentpick/config:ro
      # All of /dev/input, not one event node: the pad keeps working when it is plugged in again
      # under another number. gilrs finds it through the udev database.
      - /dev/input:/dev/input:ro
      - /run/udev:/run/udev:ro
    # Character devices of major 13 are the input devices.
    device_cgroup_rules: ["c 13:* rmw"]

  scripted-teacher:
    <<: *node
    profiles: [script]
    command:
      - run
      - joystick-teacher
      - --config
      - config/joystick-teacher.toml
      - --set
      - source="script"
      - --set
      - script="${TEACHER_SCRIPT:-config/scripts/teach-example.toml}"
      - --set
      - status_line=false

  recorder:
    <<: *node
    profiles: [record]
    # One new file per start: logs/session-<UTC time>.lcm.
    command: [log, record, --session-dir, logs]
    volumes:
      - ${FLUENTPICK_LOGS:-./logs}:/fluentpick/logs

  foxglove:
    <<: *node
    profiles: [view]
    # Foxglove or Lichtblick on any machine of the lab network opens ws://<this host>:8765;
    # the fields are redrawn from the attractor's policies after every save.
    command: [bridge, foxglove, --host, 0.0.0.0, --port, "${FLUENTPICK_FOXGLOVE_PORT:-8765}", --policies, out/policies]
    volumes:
      - ${FLUENTPICK_CONFIG_DIR:-../config}:/fluentpick/config:ro
      - ${FLUENTPICK_POLICIES:-./policies}:/fluentpick/out/policies:ro

  spy:
    image: ${FLUENTPICK_SPY_IMAGE:-fluentpick-spy:latest}
    profiles: [spy]
    network_mode: host
    environment:
      LCM_DEFAULT_URL: ${LCM_DEFAULT_URL:-udpm://239.255.76.67:7667?ttl=0}
      DISPLAY: ${DISPLAY:-:0}
    volumes:
      - /tmp/.X11-unix:/tmp/.X11-unix:ro
