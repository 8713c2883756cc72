"""``sapleg``: the SAP leg stack's command line.

Sub-commands:
    simulate  the in-process reference run of a scenario: metrics.json, trace.npz, figures.
    params    ROS 2 params files of the four nodes for a scenario.
    bag       record a live graph into a rosbag2 directory (bag record); play one back (bag play);
              summarise one (bag info); repair one whose recorder was killed (bag reindex).
    analyze   a recorded bag into the same metrics.json, trace.npz and figures as simulate.
    replay    one node alone, fed a bag's recorded inputs tick by tick; its outputs compared with the bag's.
    foxglove  the live graph, or a bag as it plays, on the Foxglove WebSocket protocol.
    sweep     many reference runs over grids / random draws of scenario keys and seeds, on Dask; sweep-report: maps.
    topic     list, info, echo, hz: the ros2 topic commands for any graph on the domain.
    param     get, set, describe: the ros2 param commands (every parameter of ours is read-only).
    report    several runs side by side in one HTML page; summary: their metrics as one table.
    robustness  stage12 against noise, delay, ground stiffness and offset: the table of docs/faults.md.
    graph-summary  the table launch_graph.sh prints at the end of a run, from its logs.
    crosscheck  the paper's scenarios on both plant backends (numba, mujoco): the table of docs/robot.md.
    conform   your node in our graph (launch_graph.sh --external), scored against ours: report, PASS/FAIL.
    bench     the benchmarks (simulate, backends, graph, robot, quadruped, floor, play, tools, checks, failures,
              recovery; scripts/bench_*.sh).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["main"]

MAX_DURATION_S = 3600.0


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


DISCOVERY_RANGES = ("OFF", "LOCALHOST", "SUBNET", "SYSTEM_DEFAULT")
"""The values rcl reads from ROS_AUTOMATIC_DISCOVERY_RANGE."""

LOOPBACK_PROFILE = "fastdds_loopback.xml"
"""The graph's profile for LOCALHOST (scripts/discovery.sh), run with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT."""


def discovery(prog: str, network: bool) -> str | None:
    """Set the ROS 2 discovery of a tool that joins the graph: this machine only (LOCALHOST) unless
    ``network`` (SUBNET) or the user's own ROS_AUTOMATIC_DISCOVERY_RANGE; say which, and the domain, on
    stderr. Returns why it cannot (a value rcl does not know), or None.

    LOCALHOST runs on the graph's own profile (config/fastdds_loopback.xml: UDP on 127.0.0.1, no shared
    memory), as scripts/discovery.sh does for the nodes, unless the user brings a Fast DDS profile: rmw's
    LOCALHOST adds shared memory, whose first send to an idle peer stalls every writer of the process
    333 ms (measured: bag play at 2x sent messages up to 334 ms late while a topic hz listened)."""
    from sap_leg.core.config import config_dir

    variable = "ROS_AUTOMATIC_DISCOVERY_RANGE"
    if network:
        os.environ[variable] = "SUBNET"
        if Path(os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")).name == LOOPBACK_PROFILE:
            del os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]
    elif not os.environ.get(variable):
        os.environ[variable] = "LOCALHOST"
    value = os.environ[variable]
    if value not in DISCOVERY_RANGES:
        return f"{variable}={value} is not one of {', '.join(DISCOVERY_RANGES)}"
    if value == "LOCALHOST" and not os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_dir() / LOOPBACK_PROFILE)
        os.environ[variable] = value = "SYSTEM_DEFAULT"
    shown = value
    if (
        value == "SYSTEM_DEFAULT"
        and Path(os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")).name == LOOPBACK_PROFILE
    ):
        shown = f"LOCALHOST (UDP on 127.0.0.1 only, config/{LOOPBACK_PROFILE})"  # a tool that launch_graph.sh started
    print(
        f"{prog}: discovery {shown}, ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID') or 0}", file=sys.stderr, flush=True
    )
    return None


def _duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"duration {text!r} is not a number of seconds") from None
    if not 0.0 < value <= MAX_DURATION_S:
        raise argparse.ArgumentTypeError(
            f"duration {text} s is not allowed; expected a number of seconds in (0, {MAX_DURATION_S:g}]"
        )
    return value


def _key_value(text: str) -> str:
    if "=" not in text or text.startswith("="):
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return text


def _or_nan(value: float | None) -> float:
    """A metric that may be missing (None) as a number to print."""
    return float("nan") if value is None else value


def _cmd_simulate_robot(args: argparse.Namespace) -> int:
    """``sapleg simulate`` of a robot scenario (config/robot/): the quadruped in process."""
    from sap_leg.core.config import ConfigError
    from sap_leg.core.config.robot import load_robot_scenario

    try:
        scenario = load_robot_scenario(args.scenario, settings=args.set)
    except ConfigError as exc:
        print(f"sapleg simulate: error: {exc}", file=sys.stderr)
        return 2
    from sap_leg.core.quadruped import simulate_quadruped
    from sap_leg.tools.outputs.quadruped import write_quadruped_outputs

    out_dir = Path(args.out) if args.out else Path("out") / "simulate" / scenario.name
    result = simulate_quadruped(scenario, args.duration, frames_every_s=ROBOT_FRAME_S)
    metrics = write_quadruped_outputs(
        out_dir,
        result,
        scenario,
        duration_s=args.duration,
        title=f"{scenario.name} (quadruped, MuJoCo{''.join(', ' + item for item in args.set)})",
    )
    body, legs = metrics["body"], metrics["legs"]
    print(
        f"{scenario.name}: {args.duration:g} s simulated in {result.wall_s:.3f} s wall "
        f"({metrics['real_time_factor']:.1f}x real time); trunk height error max "
        f"{1e3 * body['height_max_abs_error_m']:.2f} mm, pitch max {body['pitch_max_abs_deg']:.2f} deg; "
        "force_err_last "
        + ", ".join(f"{leg.upper()} {_or_nan(v['force_err_last_N']):.2f}" for leg, v in legs.items())
        + f" N; wrote {out_dir}/"
    )
    return 0


ROBOT_FRAME_S = 0.05  # s: the stick figure's sampling for motion.png (20 frames a second)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from sap_leg.core.config import ConfigError, load_scenario, with_settings
    from sap_leg.core.config.robot import is_robot_scenario

    if is_robot_scenario(args.scenario):
        return _cmd_simulate_robot(args)
    try:
        scenario = with_settings(load_scenario(args.scenario), args.set)
    except ConfigError as exc:
        print(f"sapleg simulate: error: {exc}", file=sys.stderr)
        return 2
    from sap_leg.core.reference_run import simulate, warm_up
    from sap_leg.tools.outputs.run import write_run_outputs

    out_dir = Path(args.out) if args.out else Path("out") / "simulate" / scenario.name
    warm_up(scenario)
    result = simulate(scenario=scenario, duration_s=args.duration)
    metrics = write_run_outputs(
        out_dir,
        result.trace,
        scenario,
        duration_s=args.duration,
        wall_s=result.wall_s,
        title=f"{scenario.name} (reference run{''.join(', ' + item for item in args.set)})",
    )
    print(
        f"{scenario.name}: {args.duration:g} s simulated in {result.wall_s:.3f} s wall "
        f"({metrics['real_time_factor']:.1f}x real time); "
        f"pos_rms_free {1e3 * (metrics['pos_rms_free_m'] or float('nan')):.2f} mm, "
        f"force_err_last {_or_nan(metrics['force_err_last_N']):.2f} N, "
        f"slip {100 * (metrics['slip_fraction'] or 0.0):.1f}%; wrote {out_dir}/"
    )
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from sap_leg.core.config import ConfigError, load_scenario
    from sap_leg.core.config.robot import is_robot_scenario, load_robot_scenario
    from sap_leg.tools.ros.params_files import write_params_files, write_robot_params_files

    overrides: dict[str, object] = {}
    if args.mode is not None:
        overrides["mode"] = args.mode
    if args.duration is not None:
        overrides["duration_s"] = args.duration
    if args.expected_recorders is not None:
        overrides["expected_recorders"] = args.expected_recorders
    try:
        robot_scenario = is_robot_scenario(args.scenario)
        if args.robot == "leg" and robot_scenario:
            raise ConfigError(
                f"scenario '{args.scenario}' is a robot scenario (config/robot/): run it with --robot quadruped"
            )
        if args.robot == "quadruped" and not robot_scenario:
            raise ConfigError(
                f"scenario '{args.scenario}' is a bench scenario of one leg: run it with --robot leg "
                "(the quadruped's are in config/robot/)"
            )
        if robot_scenario:
            if args.params_file:
                raise ConfigError(
                    "--params-file is taken for the single leg's graph only, not yet for a robot scenario"
                )
            if args.namespace not in (None, "/sap"):
                raise ConfigError(f"the quadruped's graph runs in /sap (its legs in /sap/lf ...), not {args.namespace}")
            paths = write_robot_params_files(load_robot_scenario(args.scenario), Path(args.out_dir), overrides)
        else:
            scenario = load_scenario(args.scenario)
            files = [Path(f) for f in args.params_file]
            paths = write_params_files(scenario, Path(args.out_dir), overrides, files, args.namespace or "/sap/leg")
    except ConfigError as exc:
        print(f"sapleg params: error: {exc}", file=sys.stderr)
        return 2
    for node, path in paths.items():
        print(f"{node} {path}")
    return 0


def _stop_quiet(text: str) -> float:
    """--stop-quiet S: at least one drain period (10 ms), at most the stop's 3 s bound."""
    from sap_leg.tools.bag.record import DRAIN_MAX_S, DRAIN_PERIOD_S

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not DRAIN_PERIOD_S <= value <= DRAIN_MAX_S:
        raise argparse.ArgumentTypeError(f"expected {DRAIN_PERIOD_S:g} <= S <= {DRAIN_MAX_S:g} s, got {text}")
    return value


def _cmd_bag_record(args: argparse.Namespace) -> int:
    from sap_leg.tools.bag.record import RecordOptions, record

    if not (args.all or args.topics or args.regex):
        print("sapleg bag record: error: name topics, or give -a (all) or -e REGEX", file=sys.stderr)
        return 2
    return record(
        RecordOptions(
            output=Path(args.output),
            topics=args.topics,
            all_topics=args.all,
            include_regex=args.regex,
            exclude_regex=args.exclude,
            storage=args.storage,
            duration_s=args.duration,
            split_s=args.split,
            custom_data=dict(item.split("=", 1) for item in args.custom),
            stop_quiet_s=args.stop_quiet,
        )
    )


def _bag_dir(text: str, who: str) -> Path | None:
    """The bag directory named on the command line, or None after one line saying it does not exist."""
    bag = Path(text)
    if bag.is_dir():
        return bag
    print(f"{who}: error: {bag}: no such bag directory", file=sys.stderr)
    return None


def _graph_bag(text: str, scenario: str | None, who: str) -> tuple[Path, dict[str, str], str] | None:
    """A graph's recording named on the command line: (its directory, its custom data, its scenario:
    ``scenario`` or the one the recorder stored), or None after one line saying why not."""
    from sap_leg.tools.bag.trace import bag_custom_data

    bag = _bag_dir(text, who)
    if bag is None or _not_a_bag(bag, who):
        return None
    custom = bag_custom_data(bag)
    name = scenario or custom.get("scenario")
    if not name:
        print(f"{who}: error: {bag}: the bag does not name its scenario; give --scenario", file=sys.stderr)
        return None
    return bag, custom, name


def _not_a_bag(bag: Path, who: str) -> bool:
    """True, after one line, when ``bag`` is neither a bag nor one its recorder left open."""
    from sap_leg.tools.bag.repair import is_unclosed

    if (bag / "metadata.yaml").is_file() or is_unclosed(bag):
        return False
    print(f"{who}: error: {bag}: not a rosbag2 directory (no metadata.yaml)", file=sys.stderr)
    return True


@contextlib.contextmanager
def _readable(bag: Path, who: str) -> Iterator[Path]:
    """``bag`` itself, or for a bag its recorder did not close, a closed copy of what it holds (in a
    temporary directory, removed afterwards), announced on stderr."""
    from sap_leg.tools.bag.repair import is_unclosed, recover

    if not is_unclosed(bag):
        yield bag
        return
    with tempfile.TemporaryDirectory(prefix="sapleg-recovered-") as tmp:
        found = recover(bag, Path(tmp) / bag.name)
        span = (
            ""
            if found.first_ns is None or found.last_ns is None
            else f", {(found.last_ns - found.first_ns) / 1e9:.3f} s"
        )
        print(
            f"{who}: warning: {bag}: the bag was not closed (its recorder was killed?); reading the "
            f"{sum(found.counts.values())} messages written before that{span} "
            f"({found.dropped_bytes} bytes of a torn last chunk dropped); 'sapleg bag reindex {bag}' repairs it",
            file=sys.stderr,
        )
        yield Path(tmp) / bag.name


def _positive(what: str, allow_zero: bool = False):  # noqa: ANN202 - an argparse type
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} {text!r} is not a number") from None
        if not (value >= 0.0 if allow_zero else value > 0.0) or value != value or value == float("inf"):
            raise argparse.ArgumentTypeError(
                f"{what} {text} is not allowed; expected a finite number {'>= 0' if allow_zero else '> 0'}"
            )
        return value

    return parse


def _cmd_bag_play(args: argparse.Namespace) -> int:
    import numpy as np

    from sap_leg.tools.bag.play import PlayError, PlayOptions, play, remaps
    from sap_leg.tools.bag.repair import BagRepairError

    who = "sapleg bag play"
    bag = _bag_dir(args.bag, who)
    if bag is None:
        return 2
    try:
        with _readable(bag, who) as readable:
            result = play(
                PlayOptions(
                    bag=readable,
                    topics=args.topics or [],
                    exclude_regex=args.exclude,
                    rate=args.rate,
                    clock_hz=args.clock,
                    loop=args.loop,
                    start_offset_s=args.start_offset,
                    duration_s=args.playback_duration,
                    remap=remaps(args.remap),
                    qos_overrides_path=Path(args.qos_profile_overrides_path)
                    if args.qos_profile_overrides_path
                    else None,
                    wait_for_subscribers=args.wait_for_subscribers,
                    wait_for_matching_s=0.0 if args.no_wait_for_matching else args.wait_for_matching_timeout,
                    delay_s=args.delay,
                    start_paused=args.start_paused,
                )
            )
    except (PlayError, BagRepairError) as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    late = np.asarray(result.lateness_s) * 1e3
    timing = (
        f"; sent late by p50 {np.median(late):.3f} ms, p99 {np.percentile(late, 99):.3f} ms, max {late.max():.3f} ms"
        if late.size
        else ""
    )
    total = sum(result.counts.values())
    print(
        f"{'interrupted: ' if result.interrupted else ''}played {total} messages on {len(result.counts)} topics "
        f"({result.bag_span_s:.3f} s of the bag) in {result.wall_s:.3f} s wall at rate {args.rate:g}{timing}"
    )
    if result.first_sent_s is not None:
        print(
            f"first message sent {result.first_sent_s:.2f} s after the player's process started (imports, ROS start, "
            f"the matching wait: up to --wait-for-matching-timeout)"
        )
    for topic, count in sorted(result.counts.items()):
        print(f"  {topic}: {count}")
    return 130 if result.interrupted else 0


def _cmd_bag_reindex(args: argparse.Namespace) -> int:
    from sap_leg.tools.bag.repair import BagRepairError, reindex

    bag = _bag_dir(args.bag, "sapleg bag reindex")
    if bag is None:
        return 2
    try:
        found = reindex(bag)
    except BagRepairError as exc:
        print(f"sapleg bag reindex: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{bag}: rewritten closed: {sum(found.counts.values())} messages on {len(found.counts)} topics "
        f"({found.dropped_bytes} bytes of a torn last chunk dropped)"
    )
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from sap_leg.core.config import ConfigError, load_scenario
    from sap_leg.core.metrics import scenario_metrics
    from sap_leg.core.reference_run import simulate
    from sap_leg.core.wiring import LEG_GRAPH
    from sap_leg.tools.bag.repair import BagRepairError
    from sap_leg.tools.outputs.realtime_report import recording_verdict, write_report
    from sap_leg.tools.bag.trace import BagError, parameter_changes, trace_from_bag
    from sap_leg.tools.outputs.run import write_run_outputs

    found = _graph_bag(args.bag, args.scenario, "sapleg analyze")
    if found is None:
        return 2
    bag, custom, name = found
    from sap_leg.core.config.robot import is_robot_scenario

    if custom.get("robot") == "quadruped" or is_robot_scenario(name):
        return _analyze_robot(args, bag, custom, name)
    namespace = args.namespace or custom.get("namespace", "/sap/leg")
    try:
        scenario = load_scenario(name)
        with _readable(bag, "sapleg analyze") as readable:
            result = trace_from_bag(readable, scenario, namespace=namespace)
            tick_ns = int(round(scenario.schedule.tick_s * 1e9))
            changes = [
                {
                    "t_s": round(tick * scenario.schedule.tick_s, 9),
                    "tick": tick,
                    "node": node,
                    "parameters": dict(values),
                }
                for tick, node, values in parameter_changes(readable, namespace, tick_ns, BagError)
            ]
            mode = custom.get("mode", "graph")
            verdict = recording_verdict(readable, LEG_GRAPH, scenario, mode, namespace)
    except (ConfigError, BagError, BagRepairError) as exc:
        print(f"sapleg analyze: error: {exc}", file=sys.stderr)
        return 2
    trace = result.trace
    duration = float(trace["t"][-1] - trace["t"][0] + scenario.schedule.tick_s) if trace["t"].size else 0.0
    out_dir = Path(args.out)
    title = f"{scenario.name} ({mode} bag)"
    metrics = write_run_outputs(
        out_dir,
        trace,
        scenario,
        duration_s=duration,
        wall_s=result.wall_s,
        title=title if verdict.held is not False else f"{title}: REALTIME NOT HELD",
        gain_changes=changes,
        extra={"realtime": verdict.as_dict()},
    )
    ran = simulate(scenario=scenario, duration_s=duration)
    reference = scenario_metrics(ran.trace, scenario, duration_s=duration, wall_s=ran.wall_s)
    write_report(out_dir, title, verdict, metrics, reference)
    print(
        f"{bag}: {trace['t'].size} ticks ({duration:g} s of graph time, {result.wall_s:.2f} s recorded); "
        f"pos_rms_free {1e3 * (metrics['pos_rms_free_m'] or float('nan')):.2f} mm, "
        f"force_err_last {_or_nan(metrics['force_err_last_N']):.2f} N; wrote {out_dir}/"
    )
    for line in verdict.lines():
        print(line)
    return 0


def _analyze_robot(args: argparse.Namespace, bag: Path, custom: dict[str, str], name: str) -> int:
    """``sapleg analyze`` of the quadruped's recording: the robot's outputs (body and every leg, as
    ``sapleg simulate`` writes them for the in-process robot), and the in-process run of the same scenario
    and length beside them (in_process_metrics.json; the table printed)."""
    import json

    from sap_leg.core.config import ConfigError
    from sap_leg.core.config.robot import LEGS, load_robot_scenario
    from sap_leg.core.quadruped import quadruped_metrics, simulate_quadruped
    from sap_leg.tools.bag.repair import BagRepairError
    from sap_leg.tools.bag.robot import robot_result_from_bag
    from sap_leg.tools.bag.trace import BagError
    from sap_leg.core.wiring import ROBOT_GRAPH
    from sap_leg.tools.outputs.quadruped import write_quadruped_outputs
    from sap_leg.tools.outputs.realtime_report import recording_verdict

    who = "sapleg analyze"
    if args.namespace not in (None, "/sap"):
        print(f"{who}: error: the quadruped's recording is read in /sap (its legs in /sap/lf ...)", file=sys.stderr)
        return 2
    try:
        scenario = load_robot_scenario(name)
        with _readable(bag, who) as readable:
            result = robot_result_from_bag(readable, scenario)
            verdict = recording_verdict(readable, ROBOT_GRAPH, scenario.leg, custom.get("mode", "graph"), "/sap")
    except (ConfigError, BagError, BagRepairError) as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    t = result.body["t"]
    duration = float(t[-1] - t[0] + scenario.leg.schedule.tick_s) if t.size else 0.0
    out_dir = Path(args.out)
    graph = write_quadruped_outputs(
        out_dir, result, scenario, duration_s=duration, title=f"{scenario.name} ({custom.get('mode', 'graph')} bag)"
    )
    reference = quadruped_metrics(simulate_quadruped(scenario, duration), scenario, duration_s=duration)
    (out_dir / "in_process_metrics.json").write_text(json.dumps(reference, indent=2) + "\n", encoding="utf-8")
    metrics_path = out_dir / "metrics.json"
    written = json.loads(metrics_path.read_text(encoding="utf-8"))
    metrics_path.write_text(json.dumps({**written, "realtime": verdict.as_dict()}, indent=2) + "\n", encoding="utf-8")
    print(f"{bag}: {t.size} ticks ({duration:g} s of graph time); wrote {out_dir}/")
    for line in verdict.lines():
        print(line)
    print(f"{'':<28}{'graph':>12}{'in process':>12}")
    rows = [
        (
            "trunk height max |err| mm",
            1e3 * graph["body"]["height_max_abs_error_m"],
            1e3 * reference["body"]["height_max_abs_error_m"],
        ),
        ("pitch max |deg|", graph["body"]["pitch_max_abs_deg"], reference["body"]["pitch_max_abs_deg"]),
    ]
    for leg in LEGS:
        g, r = graph["legs"][leg], reference["legs"][leg]
        rows.append((f"{leg} force_err_last N", _or_nan(g["force_err_last_N"]), _or_nan(r["force_err_last_N"])))
        rows.append((f"{leg} y_e_hat final m", g["y_e_hat_final_m"], r["y_e_hat_final_m"]))
    for label, a, b in rows:
        print(f"{label:<28}{a:>12.4f}{b:>12.4f}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from sap_leg.core.config import ConfigError, load_scenario, with_settings
    from sap_leg.tools.bag.repair import BagRepairError
    from sap_leg.tools.ros.replay import NodeFailure, ReplayError, replay

    who = "sapleg replay"
    found = _graph_bag(args.bag, args.scenario, who)
    if found is None:
        return 2
    bag, custom, name = found
    if not (args.tolerance >= 0.0):
        print(f"{who}: error: --tolerance {args.tolerance} is not allowed; expected a number >= 0", file=sys.stderr)
        return 2
    from sap_leg.core.config.robot import LEGS, is_robot_scenario, load_robot_scenario
    from sap_leg.core.schedule import BLOCKS

    robot = custom.get("robot") == "quadruped" or is_robot_scenario(name)
    leg, _, kind = args.node.rpartition("/")
    if robot and (leg not in LEGS or kind not in ("controller", "valve_loop")):
        print(
            f"{who}: error: --node {args.node}: the quadruped's replayable nodes are a leg's controller or valve_loop "
            f"(LEG/controller, LEG/valve_loop; LEG one of {', '.join(LEGS)})",
            file=sys.stderr,
        )
        return 2
    if not robot and args.node not in BLOCKS:
        print(f"{who}: error: --node {args.node}: expected one of {', '.join(BLOCKS)}", file=sys.stderr)
        return 2
    try:
        if robot:  # one leg's node of the robot: the bench's node in that leg's namespace
            scenario = load_robot_scenario(name, settings=args.set).leg
        else:
            scenario = with_settings(load_scenario(name), args.set)
    except ConfigError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    node, namespace = (kind, f"/sap/{leg}") if robot else (args.node, custom.get("namespace", "/sap/leg"))
    out = Path(args.out) if args.out else Path("out") / "replay" / f"{bag.name}-{args.node.replace('/', '-')}"
    try:
        with _readable(bag, who) as readable:
            result = replay(
                readable,
                node,
                scenario,
                out,
                namespace=namespace,
                tolerance=args.tolerance,
                settings=args.set,
                recorded_mode=custom.get("mode", ""),
            )
    except BagRepairError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    except ReplayError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, NodeFailure) else 2
    report = result.report
    for topic, entry in report["topics"].items():
        worst = max(
            ((f, v["max_abs_diff"]) for f, v in entry["fields"].items() if v["max_abs_diff"] is not None),
            key=lambda fv: fv[1],
            default=("-", None),
        )
        first = [v["first_differing_tick"] for v in entry["fields"].values() if v["first_differing_tick"] is not None]
        print(
            f"{topic}: {entry['matched']}/{entry['expected']} matched ({entry['replayed']} replayed); "
            f"max |difference| {worst[1] if worst[1] is not None else float('nan'):.3g} "
            f"({worst[0] if worst[1] else 'every field'})"
            + (f", first beyond {args.tolerance:g} at tick {min(first)}" if first else "")
        )
    if report["substituted_inputs"]:
        print(
            "inputs missing from the bag, replaced by the freshest earlier one restamped: "
            + ", ".join(f"{t} {n}" for t, n in sorted(report["substituted_inputs"].items()))
        )
    print(
        f"{'agree' if result.agree else 'DIFFER'}: {args.node} replayed over ticks "
        f"{report['ticks']['first']}..{report['ticks']['last']} "
        f"({report['ticks']['runs']} runs) in {report['wall_s']:.2f} s; wrote {out}/replay.json, {out}/replay.png"
    )
    return 0 if result.agree else 1


def _cmd_foxglove(args: argparse.Namespace) -> int:
    from sap_leg.tools.ros.foxglove import FoxgloveError, serve_bag, serve_live

    who = "sapleg foxglove"
    if args.namespace is not None and not args.namespace.startswith("/"):
        print(f"{who}: error: --namespace must start with /, got {args.namespace!r}", file=sys.stderr)
        return 2
    if args.bag is None and (args.rate != 1.0 or args.loop):
        print(f"{who}: error: --rate and --loop go with --bag", file=sys.stderr)
        return 2
    try:
        if args.bag is None:
            return serve_live(args.host, args.port, args.namespace)
        bag = _bag_dir(args.bag, who)
        if bag is None:
            return 2
        with _readable(bag, who) as readable:
            return serve_bag(readable, args.host, args.port, args.rate, args.loop)
    except FoxgloveError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port {text!r} is not an integer") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port {value} is not in 0..65535 (0: any free port)")
    return value


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sap_leg.tools.sweep.run import SpecError, load_spec, sweep
    from sap_leg.tools.sweep.report import write_sweep_report

    who = "sapleg sweep"
    if args.workers is not None and args.workers < 1:
        print(f"{who}: error: --workers {args.workers} is not allowed; expected an integer >= 1", file=sys.stderr)
        return 2
    try:
        spec = load_spec(Path(args.spec))
        summary = sweep(spec, Path(args.out), workers=args.workers, scheduler=args.scheduler, resume=args.resume)
    except SpecError as exc:
        print(f"{who}: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{'interrupted: ' if summary['interrupted'] else ''}{summary['ran']} runs in {summary['wall_s']:.1f} s "
        f"({summary['ran'] / summary['wall_s']:.2f} runs/s), {summary['failed']} failed, "
        f"{summary['done_before']} done before; "
        f"wrote {summary['results']}"
    )
    if summary["interrupted"]:
        return 130
    print(f"wrote {write_sweep_report(Path(args.out))}")
    return 0


def _cmd_sweep_report(args: argparse.Namespace) -> int:
    from sap_leg.tools.sweep.report import write_sweep_report

    out = Path(args.dir)
    if not any((out / "results.parquet").glob("part-*.parquet")):
        print(
            f"sapleg sweep-report: error: {out}: no results.parquet with results (run sapleg sweep SPEC --out {out})",
            file=sys.stderr,
        )
        return 2
    print(f"wrote {write_sweep_report(out)}")
    return 0


def _cmd_topic(args: argparse.Namespace) -> int:
    from sap_leg.tools.ros import topic

    if args.topic_command == "list":
        return topic.list_topics(args.show_types)
    if args.topic_command == "info":
        return topic.info(args.topic)
    if args.topic_command == "echo":
        return topic.echo(
            args.topic,
            once=args.once,
            field=args.field,
            csv=args.csv,
            timeout_s=args.timeout,
            reliability=args.qos_reliability,
            count=args.count,
        )
    return topic.hz(args.topic, window=args.window, duration_s=args.duration)


def _cmd_param(args: argparse.Namespace) -> int:
    from sap_leg.tools.ros import param

    if args.param_command == "get":
        return param.get(args.node, args.name)
    if args.param_command == "describe":
        return param.describe(args.node, args.name)
    if args.param_command == "list":
        return param.list_(args.node)
    if args.param_command == "dump":
        return param.dump(args.node, args.output)
    if args.param_command == "load":
        return param.load(args.node, args.file)
    return param.set_(args.node, args.name, args.value)


def _cmd_node(args: argparse.Namespace) -> int:
    from sap_leg.tools.ros import node

    if args.node_command == "list":
        return node.list_nodes()
    return node.info(args.node)


def _cmd_report(args: argparse.Namespace) -> int:
    from sap_leg.tools.outputs.report import write_report

    out = Path(args.out)
    runs = []
    for item in args.runs:
        path = Path(item)
        if (path / "metadata.yaml").is_file():  # a bag: analyse it first
            analysed = out / "runs" / path.name
            code = _cmd_analyze(argparse.Namespace(bag=str(path), out=str(analysed), scenario=None, namespace=None))
            if code:
                return code
            path = analysed
        if not ((path / "metrics.json").is_file() and (path / "trace.npz").is_file()):
            print(
                f"sapleg report: error: {item}: neither a bag nor a simulate/analyze output (metrics.json + trace.npz)",
                file=sys.stderr,
            )
            return 2
        runs.append((Path(item).name, path))
    print(f"wrote {write_report(runs, out)}")
    return 0


def _cmd_bag_info(args: argparse.Namespace) -> int:
    from sap_leg.tools.bag.info import bag_info
    from sap_leg.tools.bag.repair import BagRepairError, is_unclosed

    bag = _bag_dir(args.bag, "sapleg bag info")
    if bag is None:
        return 2
    try:
        with _readable(bag, "sapleg bag info") as readable:
            if is_unclosed(bag):
                print(
                    "Closed:            no (recorder killed?); below: what was recovered. 'sapleg bag reindex' "
                    "repairs it"
                )
            return bag_info(readable, shown_as=bag)
    except BagRepairError as exc:
        print(f"sapleg bag info: error: {exc}", file=sys.stderr)
        return 2


def _add_set(parser: argparse.ArgumentParser) -> None:
    """``--set BLOCK.KEY=VALUE`` (repeatable): a scenario value changed, validated as the YAML is."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="BLOCK.KEY=VALUE",
        help="change a scenario value (VALUE as YAML; repeatable), e.g. controller.gamma_mass=4.0",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every sub-command."""
    from sap_leg.core.schedule import BLOCKS

    parser = _Parser(prog="sapleg", description="SAP pneumatic leg: adaptive impedance control stack")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    ros = _Parser(add_help=False)  # the commands that join the graph
    ros.add_argument(
        "--network",
        action="store_true",
        help="discover the graph on the network (SUBNET); default: this machine only (LOCALHOST), or "
        "ROS_AUTOMATIC_DISCOVERY_RANGE",
    )
    sim = sub.add_parser("simulate", help="run a scenario in process (the reference run; a robot's: the quadruped)")
    sim.add_argument(
        "--scenario",
        required=True,
        help="a name in config/scenarios/ or config/robot/ (the quadruped: quadruped_trot, ...), or a path to one",
    )
    sim.add_argument("--duration", type=_duration, default=8.0, help="simulated time in s (default 8)")
    sim.add_argument("--out", help="output directory (default out/simulate/NAME/)")
    _add_set(sim)
    sim.set_defaults(func=_cmd_simulate)
    par = sub.add_parser("params", help="write the nodes' ROS 2 params files for a scenario")
    par.add_argument(
        "--scenario", required=True, help="a name in config/scenarios/ or config/robot/, or a path to a scenario YAML"
    )
    par.add_argument("--out-dir", required=True, help="directory for <node>.yaml")
    par.add_argument("--mode", choices=("lockstep", "realtime"))
    par.add_argument(
        "--robot",
        choices=("leg", "quadruped"),
        help="the graph the scenario must be for (default: the scenario's own: config/robot/ is the quadruped's)",
    )
    par.add_argument("--duration", type=float, help="graph time after which the plant stops (s); 0: until stopped")
    par.add_argument("--expected-recorders", type=int, help="recorders the plant waits for before the first tick")
    par.add_argument(
        "--params-file",
        action="append",
        default=[],
        metavar="FILE",
        help="ROS 2 params file (sapleg param dump's YAML) whose values replace the scenario's (repeatable; the "
        "run's --mode, --duration and --expected-recorders still win)",
    )
    par.add_argument(
        "--namespace", help="the graph's namespace: which sections of the files apply (default /sap/leg; a robot: /sap)"
    )
    par.set_defaults(func=_cmd_params)
    bag = sub.add_parser("bag", help="rosbag2 recordings").add_subparsers(
        dest="bag_command", required=True, parser_class=_Parser
    )
    rec = bag.add_parser("record", help="record topics into a rosbag2 directory", parents=[ros])
    rec.add_argument("topics", nargs="*", help="topic names to record")
    rec.add_argument("-o", "--output", required=True, help="bag directory to create")
    rec.add_argument("-a", "--all", action="store_true", help="record every topic")
    rec.add_argument("-e", "--regex", help="record topics matching this regular expression")
    rec.add_argument("-x", "--exclude", help="leave out topics matching this regular expression")
    rec.add_argument("-s", "--storage", choices=("mcap", "sqlite3"), default="mcap")
    rec.add_argument(
        "--duration",
        type=_duration,
        help="record S seconds of data: from the first message received, by receive time (nothing received: stop "
        "after S s)",
    )
    rec.add_argument(
        "-d", "--max-bag-duration", dest="split", type=_duration, help="start a new storage file every SPLIT_S seconds"
    )
    rec.add_argument(
        "--custom",
        action="append",
        default=[],
        type=_key_value,
        metavar="KEY=VALUE",
        help="custom_data entry of metadata.yaml",
    )
    rec.add_argument(
        "--stop-quiet",
        type=_stop_quiet,
        default=0.2,
        metavar="S",
        help="on Ctrl-C, write until nothing has arrived for S seconds (default 0.2; bounded by 3 s)",
    )
    rec.set_defaults(func=_cmd_bag_record)
    ply = bag.add_parser("play", help="play a rosbag2 recording back (ros2 bag play's options)", parents=[ros])
    ply.add_argument("bag")
    ply.add_argument("--topics", nargs="+", metavar="TOPIC", help="play only these topics")
    ply.add_argument("-x", "--exclude", metavar="REGEX", help="leave out topics matching this regular expression")
    ply.add_argument("-r", "--rate", type=_positive("rate"), default=1.0, help="playback rate (default 1: as recorded)")
    ply.add_argument(
        "--clock",
        type=_positive("clock rate"),
        nargs="?",
        const=40.0,
        metavar="HZ",
        help="publish /clock with the bag's time at HZ (default 40); a bag holding /clock plays its own",
    )
    ply.add_argument("-l", "--loop", action="store_true", help="play again from the start at the end, until Ctrl-C")
    ply.add_argument(
        "--start-offset",
        type=_positive("start offset", allow_zero=True),
        default=0.0,
        metavar="S",
        help="start S seconds after the bag's first message",
    )
    ply.add_argument(
        "--playback-duration", type=_positive("playback duration"), metavar="S", help="play S seconds of the bag"
    )
    ply.add_argument("--remap", nargs="+", default=[], metavar="OLD:=NEW", help="publish topic OLD under the name NEW")
    ply.add_argument(
        "--qos-profile-overrides-path", metavar="FILE", help="YAML: TOPIC: {history, depth, reliability, durability}"
    )
    ply.add_argument(
        "--wait-for-subscribers", action="store_true", help="start once every topic played has a subscriber"
    )
    matching = ply.add_mutually_exclusive_group()
    matching.add_argument(
        "--wait-for-matching-timeout",
        type=_positive("matching timeout"),
        default=2.0,
        metavar="S",
        help="before the first message, wait up to S s (default 2) until every subscription already in the graph "
        "on a played topic is matched",
    )
    matching.add_argument(
        "--no-wait-for-matching",
        action="store_true",
        help="publish at once, as ros2 bag play does (a listener started first misses the first messages)",
    )
    ply.add_argument(
        "--delay",
        type=_positive("delay", allow_zero=True),
        default=0.0,
        metavar="S",
        help="wait S seconds before playing",
    )
    ply.add_argument(
        "-p",
        "--start-paused",
        action="store_true",
        help="start paused (space: pause/resume, s: one message; services "
        "/sapleg_player/{pause,resume,toggle_paused,play_next})",
    )
    ply.set_defaults(func=_cmd_bag_play)
    inf = bag.add_parser("info", help="summary of a rosbag2 directory")
    inf.add_argument("bag")
    inf.set_defaults(func=_cmd_bag_info)
    rei = bag.add_parser(
        "reindex", help="repair a bag whose recorder was killed: rewrite what it holds as a closed bag"
    )
    rei.add_argument("bag")
    rei.set_defaults(func=_cmd_bag_reindex)
    ana = sub.add_parser("analyze", help="metrics, trace and figures of a recorded bag")
    ana.add_argument("bag", help="rosbag2 directory")
    ana.add_argument("--out", required=True, help="output directory")
    ana.add_argument("--scenario", help="scenario of the run (default: the one the recorder stored)")
    ana.add_argument("--namespace", help="the graph's namespace (default: the one the recorder stored, or /sap/leg)")
    ana.set_defaults(func=_cmd_analyze)
    rpl = sub.add_parser(
        "replay",
        help="one node alone, fed a recording's inputs tick by tick; its outputs against the recorded ones",
        parents=[ros],
    )
    rpl.add_argument("bag", help="rosbag2 directory (the graph's recording)")
    rpl.add_argument(
        "--node",
        required=True,
        help=f"the node to replay: {', '.join(BLOCKS)}; of the quadruped, a leg's: lf/controller, rh/valve_loop ...",
    )
    rpl.add_argument("--out", help="output directory (default out/replay/BAG-NODE/)")
    rpl.add_argument("--scenario", help="scenario of the node's parameters (default: the one the recorder stored)")
    _add_set(rpl)
    rpl.add_argument(
        "--tolerance", type=float, default=0.0, help="largest |difference| that agrees (default 0: exactly)"
    )
    rpl.set_defaults(func=_cmd_replay)
    swp = sub.add_parser(
        "sweep", help="many reference runs over a grid / random draws of scenario keys and seeds, on Dask"
    )
    swp.add_argument("spec", help="sweep spec YAML (config/sweeps/*.yaml)")
    swp.add_argument("--out", required=True, help="output directory (results.parquet, maps, report.html)")
    where = swp.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="worker processes of a LocalCluster (default: the cores)")
    where.add_argument(
        "--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask cluster (dask scheduler / dask worker)"
    )
    swp.add_argument("--resume", action="store_true", help="run only the runs not yet in DIR/results.parquet")
    swp.set_defaults(func=_cmd_sweep)
    swr = sub.add_parser("sweep-report", help="maps of a sweep's results.parquet (PNG and report.html)")
    swr.add_argument("dir", help="the sweep's --out directory")
    swr.set_defaults(func=_cmd_sweep_report)
    fox = sub.add_parser(
        "foxglove",
        help="the live graph (or a bag) on the Foxglove WebSocket protocol, for Foxglove or Lichtblick",
        parents=[ros],
    )
    fox.add_argument("--port", type=_port, default=8765, help="TCP port (default 8765; 0: any free port)")
    fox.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    fox.add_argument("--namespace", help="only the topics of this graph namespace (with its /clock and /diagnostics)")
    fox.add_argument("--bag", help="serve this rosbag2 recording as it plays instead of the live graph")
    fox.add_argument("--rate", type=_positive("rate"), default=1.0, help="with --bag: playback rate (default 1)")
    fox.add_argument("--loop", action="store_true", help="with --bag: play again from the start at the end")
    fox.set_defaults(func=_cmd_foxglove)
    top = sub.add_parser("topic", help="ros2 topic commands").add_subparsers(
        dest="topic_command", required=True, parser_class=_Parser
    )
    tl = top.add_parser("list", help="topics of the graph", parents=[ros])
    tl.add_argument("-t", "--show-types", action="store_true", help="print each topic's type in brackets")
    ti = top.add_parser("info", help="type and publisher/subscription counts of a topic", parents=[ros])
    ti.add_argument("topic")
    te = top.add_parser("echo", help="print a topic's messages", parents=[ros])
    te.add_argument("topic")
    te.add_argument("--once", action="store_true", help="print one message and exit")
    te.add_argument("--field", help="print only this field (dotted path), one value per line")
    te.add_argument("--csv", action="store_true", help="print each message (or --field) as one CSV row")
    te.add_argument("--timeout", type=_duration, help="exit with status 1 when nothing arrives within S seconds")
    te.add_argument("--qos-reliability", choices=("reliable", "best_effort"), help="default: what the publishers offer")
    te.add_argument("--count", type=int, help="exit after this many messages")
    th = top.add_parser("hz", help="receive rate of a topic", parents=[ros])
    th.add_argument("topic")
    th.add_argument("--window", "-w", type=int, default=10000, help="messages in the rate window (default 10000)")
    th.add_argument("--duration", type=_duration, help="stop after S seconds")
    for p in (tl, ti, te, th):
        p.set_defaults(func=_cmd_topic)
    prm = sub.add_parser("param", help="ros2 param commands").add_subparsers(
        dest="param_command", required=True, parser_class=_Parser
    )
    pg = prm.add_parser("get", help="a parameter's value", parents=[ros])
    pg.add_argument("node", help="fully qualified node name, e.g. /sap/leg/valve_loop")
    pg.add_argument("name")
    ps = prm.add_parser(
        "set",
        help="set a parameter (the leg's live gains; the rest is read-only: param describe says which)",
        parents=[ros],
    )
    ps.add_argument("node", help="fully qualified node name, e.g. /sap/leg/valve_loop")
    ps.add_argument("name")
    ps.add_argument("value", help="YAML text, as ros2 param set reads it")
    pd = prm.add_parser("describe", help="a parameter's descriptor: type, unit, range, read-only", parents=[ros])
    pd.add_argument("node", help="fully qualified node name, e.g. /sap/leg/valve_loop")
    pd.add_argument("name")
    pl = prm.add_parser("list", help="the parameter names of a node", parents=[ros])
    pl.add_argument("node", help="fully qualified node name, e.g. /sap/leg/controller")
    pdu = prm.add_parser("dump", help="every parameter of a node, as ros2 param dump's YAML", parents=[ros])
    pdu.add_argument("node", help="fully qualified node name, e.g. /sap/leg/controller")
    pdu.add_argument("-o", "--output", metavar="FILE", help="write the YAML here (default: standard output)")
    plo = prm.add_parser("load", help="set a node's parameters from a param dump file", parents=[ros])
    plo.add_argument("node", help="fully qualified node name, e.g. /sap/leg/controller")
    plo.add_argument("file", help="a ros2 param dump YAML file (its NODE or /** section)")
    for p in (pg, ps, pd, pl, pdu, plo):
        p.set_defaults(func=_cmd_param)
    nod = sub.add_parser("node", help="ros2 node commands").add_subparsers(
        dest="node_command", required=True, parser_class=_Parser
    )
    nl = nod.add_parser("list", help="the nodes of the graph", parents=[ros])
    ni = nod.add_parser("info", help="a node's publishers, subscribers, services and actions with types", parents=[ros])
    ni.add_argument("node", help="fully qualified node name, e.g. /sap/leg/controller")
    for p in (nl, ni):
        p.set_defaults(func=_cmd_node)
    rep = sub.add_parser("report", help="several runs side by side in one HTML page")
    rep.add_argument("runs", nargs="+", help="simulate/analyze output directories or bags")
    rep.add_argument("--out", required=True, help="output directory (report.html)")
    rep.set_defaults(func=_cmd_report)
    for name, help_text in PROGRAMS.items():
        program = sub.add_parser(name, help=help_text, add_help=False)
        program.add_argument("args", nargs=argparse.REMAINDER, help="its own arguments (--help lists them)")
        program.set_defaults(func=_cmd_program)
    ben = sub.add_parser(
        "bench", help="benchmarks: each prints its figures and saves them as DIR/NAME.json (scripts/bench_*.sh)"
    )
    ben.add_argument(
        "--save",
        default="out/bench",
        metavar="DIR",
        help="where the output file NAME.json goes (default out/bench; the docs' figures: docs/bench-results)",
    )
    ben.add_argument("name", choices=BENCHMARKS, help="which benchmark")
    ben.add_argument("args", nargs=argparse.REMAINDER, help="its own arguments (--help lists them)")
    ben.set_defaults(func=_cmd_bench)
    return parser


PROGRAMS = {
    "summary": "the metrics of several run directories side by side as one table",
    "robustness": "stage12 against sensor noise, delay, a stiffness step and a ground offset (docs/faults.md)",
    "graph-summary": "the end-of-run table of launch_graph.sh, from a run's logs (and bag)",
    "crosscheck": "the paper's four scenarios on the numba and the mujoco plant, side by side (docs/robot.md)",
    "conform": "your node in our graph, run and scored against ours: a report, PASS/FAIL (docs/your-node.md)",
}
_PROGRAM_MODULES = {
    "summary": "outputs.summary",
    "robustness": "sweep.robustness",
    "graph-summary": "graph.summary",
    "crosscheck": "outputs.crosscheck",
    "conform": "conform",
}
BENCHMARKS = (
    "simulate",
    "backends",
    "graph",
    "robot",
    "quadruped",
    "floor",
    "play",
    "tools",
    "checks",
    "failures",
    "recovery",
)


def _run_module(module: str, prog: str, argv: list[str]) -> int:
    import importlib

    return int(importlib.import_module(f"sap_leg.tools.{module}").main(argv, prog=prog))


def _cmd_program(args: argparse.Namespace) -> int:
    return _run_module(_PROGRAM_MODULES[args.command], f"sapleg {args.command}", args.args)


def _cmd_bench(args: argparse.Namespace) -> int:
    from sap_leg.tools.bench.record import run_saved

    prog = f"sapleg bench {args.name}"
    return run_saved(args.name, args.args, Path(args.save), lambda argv: _run_module(f"bench.{args.name}", prog, argv))


_EXTRAS = {
    "ros": (
        "the ROS 2 runtime",
        (
            "rclpy",
            "rcl_interfaces",
            "rmw",
            "builtin_interfaces",
            "std_msgs",
            "std_srvs",
            "sensor_msgs",
            "geometry_msgs",
            "rosgraph_msgs",
            "diagnostic_msgs",
            "sap_leg_interfaces",
        ),
    ),
    "sweep": ("Dask and pandas", ("dask", "distributed", "pandas", "pyarrow", "tqdm")),
    "foxglove": ("the Foxglove SDK", ("foxglove",)),
}
"""pyproject's extras, and the top-level modules each brings (``pip install .`` alone has none of them)."""


def _extra_of(module: str) -> tuple[str, str] | None:
    """(extra, what it is) that provides ``module``, or None for a module of no extra."""
    top = module.split(".")[0]
    for extra, (what, modules) in _EXTRAS.items():
        if top in modules:
            return extra, what
    return None


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sapleg`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in PROGRAMS:  # its own parser takes every argument, options first too (--stress,
        # --help): argparse's REMAINDER does not take an option that comes first
        return _run_module(_PROGRAM_MODULES[argv[0]], f"sapleg {argv[0]}", argv[1:])
    args = build_parser().parse_args(argv)
    if hasattr(args, "network"):
        command = " ".join(
            str(getattr(args, key))
            for key in ("command", "topic_command", "param_command", "node_command", "bag_command")
            if getattr(args, key, None)
        )
        problem = discovery(f"sapleg {command}", args.network)
        if problem:
            print(f"sapleg {command}: error: {problem}", file=sys.stderr)
            return 2
    try:
        return int(args.func(args))
    except ModuleNotFoundError as exc:
        extra = _extra_of(exc.name or "")
        if extra is None:
            raise
        print(
            f"sapleg {args.command}: error: this command needs {extra[1]} (module '{exc.name}' is not installed): "
            f"pip install '.[{extra[0]}]' from the checkout, or scripts/setup.sh",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:  # Ctrl-C (or SIGTERM in a topic command) where the command has no stop of its own
        print(f"sapleg {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
