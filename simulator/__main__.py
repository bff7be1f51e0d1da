"""``grasp-sim`` (= ``python -m fuzzygrasp.simulator``).

    grasp-sim trials --objects DIR|builtin|paper|library --trials 10 --seed S --transport zenoh|http
                     --service ADDR --calib-error 0.005,2.0 --json OUT.json --report DIR
                     [--planner fuzzy|standard|k1|random|grconvnet[,more...]] [--no-noise] [--hold-s 3]
    grasp-sim demo [--trials 2] [--report DIR]
    grasp-sim clutter --scene packed|pile --rounds 20 [--no-background] ...  (simulator/clutter_report.py)

``--service`` default: ``zenoh://tcp/127.0.0.1:7447`` for zenoh, ``http://127.0.0.1:8000`` for
http. ``--planner`` takes a comma list; the first is the main result, the others are baselines run
on the same seeded trials. ``demo`` starts the service itself on free loopback ports, runs every
built-in object over Zenoh, prints the table, writes the report and stops the service.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import fuzzygrasp.simulator  # noqa: F401  (picks the GL backend before mujoco is imported)


def _calib(s: str) -> tuple[float, float]:
    try:
        t, r = (float(x) for x in s.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError("--calib-error: give 'TRANSLATION_M,ROTATION_DEG', e.g. 0.005,2.0") from None
    if t < 0 or r < 0:
        raise argparse.ArgumentTypeError("--calib-error: both values must be >= 0")
    return t, r


def _planners(s: str) -> tuple[str, ...]:
    from fuzzygrasp.simulator.trial import PLANNERS

    out = tuple(p.strip() for p in s.split(",") if p.strip())
    bad = [p for p in out if p not in PLANNERS]
    if bad or not out:
        raise argparse.ArgumentTypeError(f"--planner: choose from {', '.join(PLANNERS)} (comma list), got {s!r}")
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="grasp-sim", description="MuJoCo Baxter grasp trials against the planning service")
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("trials", help="run trials against a running service")
    t.add_argument(
        "--objects",
        default="builtin",
        help="'builtin' (the paper's 9 objects), 'paper' (the 7 of its tables), 'library' (the object library, "
        "simulator/assets/objects/library) or a directory of object MJCF files; objects marked not graspable are skipped",
    )
    t.add_argument("--trials", type=int, default=10)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--transport", choices=("zenoh", "http"), default="zenoh")
    t.add_argument("--service", default=None, help="service address (zenoh://tcp/HOST:PORT or http://HOST:PORT)")
    t.add_argument("--calib-error", type=_calib, default=(0.005, 2.0), help="hand-eye calibration error 'm,deg'")
    t.add_argument("--calib-pivot", choices=("workspace", "camera"), default="workspace")
    t.add_argument("--planner", type=_planners, default=("fuzzy",))
    t.add_argument("--no-noise", action="store_true", help="switch the Kinect depth/RGB noise model off")
    t.add_argument(
        "--no-standard-compare", action="store_true", help="do not re-send frames with standard EM for Table 1"
    )
    t.add_argument("--hold-s", type=float, default=3.0)
    t.add_argument("--timeout-s", type=float, default=10.0, help="client timeout per request")
    t.add_argument("--json", type=Path, default=None, help="write the summary here")
    t.add_argument("--report", type=Path, default=None, help="write report.md, overlays and the chart here")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    d = sub.add_parser("demo", help="start the service, run a short trial set over Zenoh, report, stop")
    d.add_argument("--trials", type=int, default=2)
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--report", type=Path, default=Path("demo-report"))
    d.add_argument("--json", type=Path, default=None)
    from fuzzygrasp.simulator.clutter_report import add_parser as add_clutter

    add_clutter(sub, _calib, _planners)
    return p


def run_trials(args: argparse.Namespace, service: str | None = None) -> dict:
    from fuzzygrasp.simulator.experiments import ExperimentConfig, markdown_report, run_experiment, write_report
    from fuzzygrasp.simulator.objects import discover, split_graspable
    from fuzzygrasp.simulator.trial import TrialConfig

    addr = (
        service
        or args.service
        or ("zenoh://tcp/127.0.0.1:7447" if args.transport == "zenoh" else "http://127.0.0.1:8000")
    )
    if args.transport == "zenoh" and not addr.startswith("zenoh"):
        raise SystemExit(f"--service: a zenoh address looks like zenoh://tcp/127.0.0.1:7447, got {addr!r}")
    if args.transport == "http" and not addr.startswith("http"):
        raise SystemExit(f"--service: an http address looks like http://127.0.0.1:8000, got {addr!r}")
    objects, skipped = split_graspable(discover(args.objects))
    if skipped:
        names = ", ".join(o.name for o in skipped)
        print(f"--objects {args.objects}: skipping {len(skipped)} marked not graspable: {names}", file=sys.stderr)
    if not objects:
        raise SystemExit(f"--objects {args.objects}: every object is marked not graspable")
    tcfg = TrialConfig(
        calib_t_m=args.calib_error[0],
        calib_rot_deg=args.calib_error[1],
        calib_pivot=args.calib_pivot,
        noise=not args.no_noise,
        planner=args.planner[0],
        compare_standard=not args.no_standard_compare,
        hold_s=args.hold_s,
    )
    cfg = ExperimentConfig(
        objects=str(args.objects),
        trials=args.trials,
        seed=args.seed,
        transport=args.transport,
        service=addr,
        trial=tcfg,
        planners=tuple(args.planner),
    )

    def factory():
        from fuzzygrasp.client import GraspClient

        return GraspClient(addr, timeout_s=args.timeout_s)

    out, records, summaries = run_experiment(
        cfg, objects, factory, progress=not args.quiet, pictures=args.report is not None
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2, sort_keys=True))
    if args.report:
        write_report(args.report, records, summaries, out["config"])
    print(markdown_report(summaries, out["config"]))
    return out


def demo(args: argparse.Namespace) -> int:
    from fuzzygrasp.client.testing import ServiceProcess, ServiceStartError

    print("starting the planning service on free loopback ports ...", flush=True)
    try:
        svc = ServiceProcess(workers=1).start()
    except ServiceStartError as exc:
        print(f"grasp-sim demo: {exc}", file=sys.stderr)
        return 1
    print(svc.ready_line, flush=True)
    try:
        ns = argparse.Namespace(
            objects="builtin",
            trials=args.trials,
            seed=args.seed,
            transport="zenoh",
            service=None,
            calib_error=(0.005, 2.0),
            calib_pivot="workspace",
            planner=("fuzzy",),
            no_noise=False,
            no_standard_compare=False,
            hold_s=3.0,
            timeout_s=20.0,
            json=args.json,
            report=args.report,
            quiet=False,
        )
        run_trials(ns, service=svc.zenoh_url)
        print(f"report written to {args.report}/report.md", flush=True)
    finally:
        rc = svc.stop()
        print(f"service stopped (exit code {rc})", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.cmd == "trials":
        run_trials(args)
        return 0
    if args.cmd == "clutter":
        from fuzzygrasp.simulator.clutter_report import run_cli

        run_cli(args)
        return 0
    return demo(args)


if __name__ == "__main__":
    sys.exit(main())
