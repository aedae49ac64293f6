"""pcc-replay command line: generate, play, report, compare, run, view, export."""
import argparse
import json
import os
import sys

from . import ReplayError, __version__

# The bundled default robot (a copy of config/default.yaml, carried as package data).
DEFAULT_CONFIG = os.path.join(os.path.dirname(__file__), "data", "default.yaml")
DEFAULT_RUN_URL = "udpm://239.255.76.67:7691?ttl=0"


def _common(p):
    p.add_argument("--config", default=DEFAULT_CONFIG,
                   help="the daemon's YAML configuration (robot limits, channels); default: the bundled "
                        "default robot (config/default.yaml)")


def _report_args(p):
    p.add_argument("--json", help="also write the report as JSON to this file")
    p.add_argument("--plot", metavar="DIR", help="write PNG plots into DIR")
    p.add_argument("--max-p99-latency-us", type=float, help="exit 1 if the p99 end-to-end latency is above this")
    p.add_argument("--max-pose-error", type=float, help="exit 1 if any answer misses its target by more (m and rad)")
    p.add_argument("--check-caps", action="store_true",
                   help="exit 1 if any tick changed the configuration by more than daemon.motion's caps allow")


def parser():
    ap = argparse.ArgumentParser(prog="pcc-replay", description=__doc__)
    ap.add_argument("--version", action="version", version=f"pcc-replay {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="write a target stream (LCM log, or JSON lines if the name ends .jsonl)")
    _common(g)
    g.add_argument("--shape", default="circle", choices=("circle", "figure8", "random", "planar", "through-straight"))
    g.add_argument("--rate", type=float, default=1000.0, help="targets per second [Hz]")
    g.add_argument("--duration", type=float, default=5.0, help="[s]")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--output", "-o", required=True)
    p = sub.add_parser("play", help="publish a stream and record what the daemon answers")
    _common(p)
    p.add_argument("input", help="LCM log (its own, or any lcm-logger log) or JSON lines")
    p.add_argument("--channel", metavar="SRC[=DST]",
                   help="read targets from channel SRC of an LCM log and publish them on DST "
                        "(default: the config's target channel for both)")
    p.add_argument("--speed", type=float, default=1.0, help="timing factor; 0 = as fast as possible")
    p.add_argument("--loop", type=int, default=1, help="play the stream N times back to back")
    p.add_argument("--from", dest="t_from", type=float, help="start this many seconds into the stream")
    p.add_argument("--to", dest="t_to", type=float, help="stop this many seconds into the stream")
    p.add_argument("--lcm-url", default=None, help="default: the config's daemon.lcm_url, else LCM's default")
    p.add_argument("--record", "-o", required=True, help="LCM log to record into")
    r = sub.add_parser("report", help="report on a recording")
    _common(r)
    r.add_argument("recording")
    r.add_argument("--floor", metavar="FILE",
                   help="a machine-floor measurement (floor.json of `run --baseline`, or pcc-timer-floor's output) "
                        "to read the tick jitter against")
    _report_args(r)
    c = sub.add_parser("compare", help="hold a candidate recording against a baseline of the same stream")
    _common(c)
    c.add_argument("baseline")
    c.add_argument("candidate")
    c.add_argument("--max-bending-diff", type=float, default=1e-9,
                   help="[rad] per segment (default 1e-9; with motion caps at least what --timing-ticks allow)")
    c.add_argument("--max-length-diff", type=float, default=1e-9,
                   help="[m] per segment (default 1e-9; with motion caps at least what --timing-ticks allow)")
    c.add_argument("--timing-ticks", type=float, default=3.0,
                   help="with daemon.motion rate caps, where a target lands within a tick decides where the arm "
                        "is when the next is solved: answers may differ by what the caps allow in this many ticks "
                        "(default 3) plus the largest difference of the two runs' target timing")
    c.add_argument("--max-status-changes", type=int, default=0, help="(default 0)")
    c.add_argument("--max-deadline-changes", type=int, default=0,
                   help="answers that are BUDGET_EXCEEDED in one recording only (default 0)")
    c.add_argument("--max-p50-increase-us", type=float, help="fail when a stage's p50 rose by more, beyond noise")
    c.add_argument("--max-p99-increase-us", type=float, help="fail when a stage's p99 rose by more, beyond noise")
    c.add_argument("--json", help="also write the comparison as JSON to this file")
    c.add_argument("--plot", metavar="DIR", help="write PNG plots into DIR")
    u = sub.add_parser("run", help="start pcc-ikd, play a stream against it, stop it, report")
    _common(u)
    u.add_argument("--input", help="stream to play (default: generate one)")
    u.add_argument("--shape", default="circle", choices=("circle", "figure8", "random", "planar", "through-straight"))
    u.add_argument("--rate", type=float, default=1000.0)
    u.add_argument("--duration", type=float, default=5.0)
    u.add_argument("--seed", type=int, default=0)
    u.add_argument("--speed", type=float, default=1.0)
    u.add_argument("--lcm-url", default=DEFAULT_RUN_URL, help=f"a private URL by default ({DEFAULT_RUN_URL})")
    u.add_argument("--daemon", help="pcc-ikd binary (default: the clone's build/release/pcc-ikd, else pcc-ikd on PATH)")
    u.add_argument("--out", default="out", help="folder for the stream, recording, daemon log and report")
    u.add_argument("--baseline", action="store_true",
                   help="measure the machine's timer floor during the run (cyclictest, else pcc-timer-floor) and "
                        "report the daemon's tick jitter against it")
    u.add_argument("--tick-phase", choices=("free", "follow_targets", "both"), default=None,
                   help="the daemon's daemon.tick_phase for this run (default: the config's); both: one run each, "
                        "side by side")
    _report_args(u)
    v = sub.add_parser("view", help="a live 3-D view of the arm in Rerun, from the bus or from an LCM log "
                                    "(pip install './tools[view]')")
    _common(v)
    v.add_argument("log", nargs="?", help="an lcm-logger log to view on its own time line (default: the bus, live)")
    v.add_argument("--lcm-url", default=None, help="default: the config's daemon.lcm_url, else LCM's default")
    v.add_argument("--save", metavar="OUT.rrd", help="write the recording to this file instead of opening a viewer")
    v.add_argument("--web", action="store_true", help="serve Rerun's web viewer (for a machine without a display)")
    v.add_argument("--web-port", type=int, default=9090, help="the web viewer's port (default 9090)")
    v.add_argument("--grpc-port", type=int, default=9876,
                   help="with --web: the port the recording is served on to the viewer (default 9876)")
    v.add_argument("--scene-hz", type=float, default=30.0,
                   help="the 3-D scene is logged at most this often per second of the time line (default 30); "
                        "every message goes to the time series")
    v.add_argument("--duration", type=float, help="live: stop after this many seconds (default: until Ctrl-C)")
    x = sub.add_parser("export", help="an LCM log as MCAP for Foxglove and Lichtblick (JSON messages, "
                                      "foxglove.SceneUpdate of the arm)")
    _common(x)
    x.add_argument("log", help="an lcm-logger log (or a pcc-replay recording)")
    x.add_argument("--mcap", required=True, metavar="OUT", help="the MCAP file to write")
    x.add_argument("--scene-hz", type=float, default=50.0,
                   help="/pcc/scene at most this often per second of the log (default 50); every LCM message "
                        "is exported")
    return ap


def _view(args, settings):
    from . import view
    rr = view._rerun()
    address = view.start(rr, args.save, args.web, args.web_port, spawn=not args.save and not args.web,
                         grpc_port=args.grpc_port)
    if address:
        print(f"pcc-replay view: Rerun's web viewer at {address}", flush=True)
    if args.log:
        st = view.view_log(settings, args.log, args.scene_hz, rr)
    else:
        url = args.lcm_url if args.lcm_url is not None else settings.lcm_url
        print(f"pcc-replay view: live from {url or 'the default LCM URL'} (Ctrl-C stops)", flush=True)
        st = view.view_live(settings, url, args.scene_hz, args.duration, rr)
    print(f"pcc-replay view: {st.configurations} configurations, {st.scenes} scenes"
          + (f" written to {args.save}" if args.save else ""), flush=True)
    if args.web and args.log:  # keep serving the recording until interrupted
        while True:
            import time
            time.sleep(1)
    rr.disconnect()
    return 0 if st.configurations else 1


def _report_on(args, settings, recording, floor=None, json_path=None, plot_dir=None):
    """The report of one recording: the table, the floor beside it when there
    is one, JSON and plots when asked, and the thresholds. Returns (failures, report)."""
    from . import floor as floor_mod, report
    r = report.analyse(*report.load_recording(recording, settings), settings.segments, settings.caps())
    print(report.format_table(r))
    if floor is not None:
        r["floor"] = floor_mod.versus(r, floor)
        print(floor_mod.format_versus(r["floor"]))
    if json_path:
        report.write_json(r, json_path)
        print(f"report written to {json_path}")
    if plot_dir:
        for f in report.plot(r, plot_dir):
            print(f"plot: {f}")
    failures = report.check_thresholds(r, args.max_p99_latency_us, args.max_pose_error, args.check_caps)
    for f in failures:
        print(f"pcc-replay: threshold exceeded: {f}", file=sys.stderr)
    return failures, r


def _report(args, settings, recording):
    floor = None
    if args.floor:
        try:
            with open(args.floor) as f:
                floor = json.load(f)
            floor["lateness_us"]["p50"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise ReplayError(f"{args.floor}: not a floor measurement ({e})")
    failures, _ = _report_on(args, settings, recording, floor, args.json, args.plot)
    return 1 if failures else 0


def _run_once(args, settings, stream, out, tick_phase):
    """One daemon, one replay, one report: returns (exit code, report)."""
    from . import floor as floor_mod, play
    from .run import Daemon, default_daemon
    os.makedirs(out, exist_ok=True)
    binary = args.daemon or default_daemon()
    recording = os.path.join(out, "recording.lcm")
    extra = ["--tick-phase", tick_phase] if tick_phase else []
    daemon = Daemon(binary, args.config, args.lcm_url, os.path.join(out, "pcc-ikd.log"), extra)
    floor = None
    try:
        daemon.wait_ready(args.lcm_url, settings.channel_configuration)
        if args.baseline:
            span = (stream[-1][0] - stream[0][0]) / (args.speed or 1.0) + 0.5
            floor = floor_mod.Floor(settings.rate_hz, span, settings.priority, settings.cpu, binary)
        sent, got = play.play(stream, args.lcm_url, settings, recording, args.speed)
    finally:
        code = daemon.stop()
    print(f"sent {sent} targets, recorded {got} configurations: {recording}; pcc-ikd exited with {code}")
    measured = None
    if floor is not None:
        measured = floor.result()
        with open(os.path.join(out, "floor.json"), "w") as f:
            json.dump(measured, f, indent=1)
    failures, r = _report_on(args, settings, recording, measured, args.json or os.path.join(out, "report.json"),
                             args.plot or os.path.join(out, "plots"))
    return (1 if failures or code != 0 else 0), r


def _run(args, settings):
    from . import generate, streams
    os.makedirs(args.out, exist_ok=True)
    if args.input:
        stream = streams.read(args.input, settings.channel_target)
    else:
        gen = generate.generate(settings, args.shape, args.rate, args.duration, args.seed)
        path = os.path.join(args.out, f"{args.shape}.lcm")
        generate.write(gen, path, settings)
        stream = streams.read(path, settings.channel_target)
        print(f"generated {len(stream)} targets ({args.shape}, {args.rate:g} Hz, {args.duration:g} s): {path}")
    if args.tick_phase != "both":
        return _run_once(args, settings, stream, args.out, args.tick_phase)[0]
    # The same stream against both tick phases, one after the other, and the two side by side.
    rc, results = 0, {}
    for mode in ("free", "follow_targets"):
        print(f"== tick_phase: {mode}")
        code, results[mode] = _run_once(args, settings, stream, os.path.join(args.out, mode), mode)
        rc |= code
    print("== tick phase, side by side [us]")
    print(f"{'':<16}{'e2e p50':>10}{'e2e p99':>10}{'wait p50':>10}{'period p50':>12}{'period p99':>12}")
    for mode, r in results.items():
        e, w, p = r["latency_us"]["end_to_end"] or {}, r["latency_us"]["wait_for_tick"] or {}, r["tick_period_us"] or {}
        print(f"{mode:<16}{e.get('p50', 0):>10.1f}{e.get('p99', 0):>10.1f}{w.get('p50', 0):>10.1f}"
              f"{p.get('p50', 0):>12.1f}{p.get('p99', 0):>12.1f}")
    return rc


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        from . import config
        settings = config.load(args.config)
        if args.command == "generate":
            from . import generate
            stream = generate.generate(settings, args.shape, args.rate, args.duration, args.seed)
            generate.write(stream, args.output, settings)
            print(f"{len(stream)} targets ({args.shape}, {args.rate:g} Hz, {args.duration:g} s) written to {args.output}")
            return 0
        if args.command == "play":
            from . import play, streams
            src, _, dst = (args.channel or settings.channel_target).partition("=")
            stream = streams.read(args.input, src)
            stream = streams.looped(streams.window(stream, args.t_from, args.t_to), args.loop)
            url = args.lcm_url if args.lcm_url is not None else settings.lcm_url
            sent, got = play.play(stream, url, settings, args.record, args.speed,
                                  target_channel=dst or settings.channel_target)
            print(f"sent {sent} targets, recorded {got} configurations into {args.record}")
            if got == 0:
                raise ReplayError(f"the daemon did not answer (no {settings.channel_configuration} messages on "
                                  f"{url or 'the default LCM URL'})")
            return 0
        if args.command == "report":
            return _report(args, settings, args.recording)
        if args.command == "compare":
            from . import compare, report
            from .lcmtypes import configuration_t
            base = report.load_recording(args.baseline, settings)
            cand = report.load_recording(args.candidate, settings)
            r = compare.compare(base, cand, settings.segments)
            print(compare.format_table(r))
            if args.plot:
                for f in compare.plot(r, base, cand, args.plot):
                    print(f"plot: {f}")
            max_b, max_l = args.max_bending_diff, args.max_length_diff
            moving = any(c.status == configuration_t.MOVING for rec in (base, cand) for _, c in rec[1])
            if moving and (settings.max_bending_rate or settings.max_length_rate):
                # The slewed path depends on when each target lands within a
                # tick: compare what was decided within the caps' timing
                # tolerance, plus the runs' own difference in target timing.
                # Both the senders' timing and when each daemon took the
                # target (a starved daemon takes it ticks late).
                late = max(compare.target_timing_difference_s(base, cand),
                           compare.decision_timing_difference_s(base, cand, settings.rate_hz))
                span = args.timing_ticks / settings.rate_hz + late
                max_b = max(max_b, settings.max_bending_rate * span)
                max_l = max(max_l, settings.max_length_rate * span)
                print(f"motion caps: answers compared within {args.timing_ticks:g} ticks of motion "
                      f"plus the runs' target timing difference of {late * 1e3:.2f} ms ({max_b:.3g} rad, {max_l:.3g} m)")
                r["timing_tolerance"] = {"timing_difference_s": late, "bending_rad": max_b, "length_m": max_l}
            if args.json:
                compare.write_json(r, args.json)
            failures = compare.gates(r, max_b, max_l, args.max_status_changes,
                                     args.max_p50_increase_us, args.max_p99_increase_us, args.max_deadline_changes)
            for f in failures:
                print(f"pcc-replay: regression: {f}", file=sys.stderr)
            return 1 if failures else 0
        if args.command == "run":
            return _run(args, settings)
        if args.command == "view":
            return _view(args, settings)
        if args.command == "export":
            from . import export
            counts, skipped = export.export_mcap(args.log, args.mcap, settings.channel_target,
                                                 settings.channel_configuration, args.scene_hz)
            for topic, n in sorted(counts.items()):
                print(f"{topic}: {n} messages")
            for ch, n in sorted(skipped.items()):
                print(f"pcc-replay export: channel {ch}: {n} messages that are not pcc types, not exported",
                      file=sys.stderr)
            print(f"written to {args.mcap}")
            return 0 if counts else 1
    except ReplayError as e:
        print(f"pcc-replay: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("pcc-replay: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
