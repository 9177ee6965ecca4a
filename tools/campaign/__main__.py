"""Command line of the envelope campaigns (docs/campaigns.md).

    python -m tools.campaign SPEC.yaml --out DIR [--workers N | --dask ADDRESS|local] [--resume]
    python -m tools.campaign report DIR
    python -m tools.campaign check SPEC.yaml

``run`` (the default when the first argument is a spec file) runs the campaign, ``report`` draws
the success maps and heatmaps and writes ``DIR/report.md``, ``check`` validates a spec and prints
how many runs it gives.
"""
from __future__ import annotations

import argparse
import signal
import sys

USAGE = """\
usage: python -m tools.campaign SPEC.yaml --out DIR [options]     (run a campaign)
       python -m tools.campaign run SPEC.yaml --out DIR [options] (the same)
       python -m tools.campaign report DIR [--out REPORT_DIR]     (maps and DIR/report.md)
       python -m tools.campaign check SPEC.yaml                   (validate, count the runs)

Envelope campaigns: many in-process closed-loop runs over true-wind speeds and directions, sea
states, gusts, seeds, start states and parameter overrides, on every local core (default), or on
a Dask cluster (--dask ADDRESS, --dask local). Results: one row per run in DIR/runs/ (Parquet).
The spec format is in docs/campaigns.md; examples in missions/campaigns/.

'python -m tools.campaign SUBCOMMAND --help' for the options of each.
"""


def run_parser():
    ap = argparse.ArgumentParser(
        prog="python -m tools.campaign [run]",
        description="Run a campaign: every run of SPEC not yet in DIR's table, on a local "
                    "process pool (default, all cores) or a Dask cluster.")
    ap.add_argument("spec", help="campaign spec YAML (docs/campaigns.md, missions/campaigns/)")
    ap.add_argument("--out", required=True, metavar="DIR",
                    help="campaign directory: DIR/runs/ (the table), DIR/spec.yaml, "
                         "DIR/campaign.json")
    ap.add_argument("--workers", type=int, default=None, metavar="N",
                     help="local worker processes (default: every core)")
    ap.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="run on a Dask distributed cluster: a scheduler address "
                         "(tcp://host:8786), or 'local' for a LocalCluster of --workers "
                         "processes on this machine")
    ap.add_argument("--resume", action="store_true",
                    help="continue the campaign in DIR: runs already in its table (by the hash "
                         "of their inputs) are skipped")
    ap.add_argument("--retry-failed", action="store_true",
                    help="with --resume: also run again the runs recorded as errors")
    ap.add_argument("--limit", type=int, default=None, metavar="N",
                    help="run at most N of the remaining runs (continue later with --resume)")
    ap.add_argument("--batch", type=int, default=50, metavar="N",
                    help="rows per Parquet part file (default 50; every row is on disk in the "
                         "journal as soon as its run ends)")
    ap.add_argument("--report", action="store_true", help="write the report at the end")
    ap.add_argument("--quiet", action="store_true",
                    help="no progress bar (there is none either when stderr is not a terminal)")
    return ap


def report_parser():
    ap = argparse.ArgumentParser(
        prog="python -m tools.campaign report",
        description="Draw a campaign's success maps (polar: wind direction around, wind speed "
                    "outward), travel-time and cross-track maps, MAS and heel heatmaps, the "
                    "side-by-side controller maps, and write the Markdown summary report.md.")
    ap.add_argument("dir", help="campaign directory (the --out of the run)")
    ap.add_argument("--out", default=None, metavar="REPORT_DIR",
                    help="where report.md and figures/ go (default: DIR)")
    ap.add_argument("--max-failures", type=int, default=200, metavar="N",
                    help="list at most N failed runs in report.md (default 200)")
    return ap


def check_parser():
    ap = argparse.ArgumentParser(prog="python -m tools.campaign check",
                                 description="Validate a campaign spec and print its runs count.")
    ap.add_argument("spec", help="campaign spec YAML")
    return ap


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        sys.stdout.write(USAGE)
        return 0 if argv else 2
    cmd = argv[0]
    if cmd == "report":
        return cmd_report(report_parser().parse_args(argv[1:]))
    if cmd == "check":
        return cmd_check(check_parser().parse_args(argv[1:]))
    if cmd == "run":
        argv = argv[1:]
    # SIGTERM (a job scheduler, `kill`) unwinds like Ctrl-C, so the pool is shut down and its
    # worker processes end with the campaign (they were left running behind a killed one).
    signal.signal(signal.SIGTERM, _terminate)
    return cmd_run(run_parser(), run_parser().parse_args(argv))


def _terminate(signum, frame):
    raise SystemExit(128 + signum)


def cmd_check(args):
    from tools.campaign import SpecError, count_runs, expand, load_spec

    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        sys.stderr.write(f"error: {args.spec}: {exc}\n")
        return 2
    n = sum(1 for _ in expand(spec))
    print(f"{args.spec}: campaign {spec.name!r}: {n} runs ({count_runs(spec)} combinations): "
          f"{len(spec.scenarios)} scenario(s) x {len(spec.controllers)} controller(s) x "
          f"{len(spec.override_sets)} parameter set(s) x {len(spec.speeds or [0])} wind speed(s) "
          f"x {len(spec.directions or [0])} direction(s) ({spec.dir_mode}) x "
          f"{len(spec.sea_states or [0])} sea state(s) x {len(spec.gusts or [0])} gust "
          f"setting(s) x {len(spec.start_states)} start state(s) x {len(spec.seeds or [0])} "
          f"seed(s)")
    return 0


def cmd_run(ap, args):
    from tools.campaign import CampaignError, SpecError, load_spec, run_campaign

    if args.workers is not None and args.workers < 1:
        ap.error("--workers must be at least 1")
    if args.batch < 1:
        ap.error("--batch must be at least 1")
    if args.retry_failed and not args.resume:
        ap.error("--retry-failed needs --resume")
    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        sys.stderr.write(f"error: {args.spec}: {exc}\n")
        return 2
    show = not args.quiet and sys.stderr.isatty()
    try:
        stats = run_campaign(spec, args.out, workers=args.workers, dask=args.dask,
                             resume=args.resume, retry_failed=args.retry_failed, progress=show,
                             batch_size=args.batch, limit=args.limit)
    except CampaignError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"\ninterrupted: the finished runs are in {args.out}/runs; continue "
                         f"with --resume\n")
        return 130
    except OSError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 1
    if not args.quiet:
        print(f"campaign {spec.name!r} ({stats['engine']}): {stats['total']} runs, "
              f"{stats['skipped']} already done, {stats['ran']} run now in "
              f"{stats['wall_s']:.1f} s: {stats['completed']} completed, "
              f"{stats['incomplete']} incomplete, {stats['errors']} error(s)")
        left = stats["total"] - stats["skipped"] - stats["ran"]
        if left:
            print(f"{left} run(s) left: continue with --resume")
        print(f"table: {args.out}/runs/  report: python -m tools.campaign report {args.out}")
    if args.report:
        from tools.campaign.report import make_report
        path = make_report(args.out)
        if not args.quiet:
            print(f"report: {path}")
    return 0


def cmd_report(args):
    import os

    from tools.campaign.report import make_report

    if not os.path.isdir(args.dir):
        sys.stderr.write(f"error: {args.dir}: no such campaign directory\n")
        return 2
    try:
        path = make_report(args.dir, args.out, max_failures=args.max_failures)
    except ValueError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
