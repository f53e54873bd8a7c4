"""Shared code of the system tests in tests/ (the fixtures are in tests/conftest.py).

Fixtures (tests/conftest.py):
    start_simulator(kind, **options) -> Simulator   kind "beacon-sim" | "beacon-avrsim"; stopped after the test
    beacon_sim(**options) -> Simulator              start_simulator("beacon-sim", ...)
    avr_sim(**options) -> Simulator                 start_simulator("beacon-avrsim", ...)
    no_leaked_simulators (autouse, per module)      a simulator still alive after a module is an error

support.simulators:
    Simulator(kind, *, eeprom=None, trace=None, bus_log=None, elf=None, count=None, duration=None,
              realtime=True, uart_pty=True, quiet=False, extra=(), ready_address=1, ready_timeout=30.0)
        Starts at construction; with uart_pty, ``.port`` is the pty (from the ``pty: /dev/pts/N`` line)
        and the constructor returns once beacon ``ready_address`` answers a Modbus read (None: no wait).
        ``.stop()`` (SIGTERM, then SIGKILL; returns the exit status), ``.kill()`` (power cut),
        ``.restart()`` (same options, same EEPROM), ``.wait(timeout)``, ``.poll()``, ``.alive()``,
        ``.returncode``, ``.stderr()``, ``.open_bus(baud=19200) -> RawBus``; a context manager.
    run_simulator(kind, *args, check=True, timeout=120) -> CompletedProcess[str]   a batch run
    make_eeprom(path, settings) -> path          an EEPROM image holding ``--set`` settings
    leaked_simulators(kill=True) -> list[str]    simulator children of this process still alive
support.builds: ROOT, BUILD, BEACON_SIM, AVRSIM, ELF, FAULTS_ELF, HEX, OPTIBOOT, BOOTLOADER(_ELF);
    require_build(*paths): skip locally, fail when $CI is set; simulator_path(kind)
support.modbus_frames: crc16 (the one CRC-16/MODBUS), with_crc, frame, u16, read_req, write_single,
    write_multiple, exception_frame, hexs (a --bus-script line), reply_length, check_reply, HR, IR, UNLOCK_KEY
support.raw_bus: RawBus(port, baud, alive) — transact, collect, expect_silence, drain, send,
    wait_answering(addr, timeout) -> requests sent, read_regs, read_hr, read_ir, write_hr
support.traces: trace_ticks(path) -> (header, ticks, levels) with exact ticks, merge_rows, live_trace,
    trace_header, trace_edges_after (read a running simulator's FILE.part), wait_trace_edges, read_bus_log,
    wait_simulated
support.beacon_config: Beacon (a configuration: set_args, packet, reference_edges), config_words,
    decode_trace (host decoder through the camera model), ideal_start, CLOCK_HZ, FPS, WEIGHTS
support.cli: ringdot(*args) in-process, ringdot_process(*args), mbpoll_holding(port, address, start, count)
support.mosquitto: Mosquitto(folder, port=None) — a real broker on loopback (own config file, free port;
    .url(prefix), .stop(), .start() on the same port); missing mosquitto skips locally, fails in CI; free_port()
support.example_run: render_example(folder, duration) -> video of examples/ (site, camera, trajectory),
    run_args(video, *extra) -> `ringdot run` arguments for it, EXAMPLES
"""
