"""The ``planlab`` command.

::

    planlab plan ENV.json [--planner ID ...|--planner all] [--resolution R] [--theta-steps K]
                          [--start X,Y,THETA] [--goal X,Y,THETA] [--seed N] [--json] [--png FILE]
    planlab cspace ENV.json --layer K --png FILE [--resolution R] [--theta-steps K]
    planlab bench [ENV.json ...] [--queries N] [--seed S] [--resolution R ...] [--out DIR] [--json]
    planlab figures [ENV.json|DIR ...] [--out DIR]

Exit status: 0 success; 2 invalid input (message on stderr naming the field); 3 a
requested path does not exist (the JSON still says why).  Negative coordinates go
as ``--start=-1,2,0``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

from .core.limits import DEFAULT_MAX_VOXELS

from .core.errors import InvalidInput

EXIT_OK, EXIT_INVALID, EXIT_NO_PATH = 0, 2, 3
#: The maps of a source checkout, for when the working directory has no environments/.
ROOT_ENVIRONMENTS = Path(__file__).resolve().parents[2] / "environments"


def _configuration(text: str) -> tuple[float, ...]:
    """``X,Y,THETA`` (or ``X,Y`` where θ does not matter: the planner refuses it for a polygon robot)."""
    parts = [p for p in text.replace(" ", "").split(",") if p != ""]
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers X,Y,THETA, got {text!r}") from None
    return tuple(values)


def _environment_files(items: list[str]) -> list[Path]:
    """The files named, folders expanded; none named: ./environments, else the checkout's."""
    if not items:
        items = ["environments" if Path("environments").is_dir() else str(ROOT_ENVIRONMENTS)]
    files: list[Path] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            files.extend(sorted(p for p in path.iterdir() if p.suffix in (".json", ".geojson")))
        else:
            files.append(path)
    if not files:
        raise InvalidInput("environments", f"no environment files in {', '.join(items)}")
    return files


def _planner_list(values: list[str] | None) -> list[str]:
    out: list[str] = []
    for value in values or ["all"]:
        out.extend(v for v in value.split(",") if v)
    return out


# --------------------------------------------------------------------------- commands


def cmd_plan(args) -> int:
    from .core.environment import load_environment
    from .pipeline import run_plan

    env = load_environment(args.environment)
    params: dict[str, dict] = {}
    planners = _planner_list(args.planner)
    if args.seed is not None and ("wrn" in planners or "all" in planners):
        params["wrn"] = {"seed": args.seed}
    document = run_plan(
        env, planners, resolution=args.resolution, theta_steps=args.theta_steps,
        queries=[(args.start, args.goal)], params=params, mode=args.mode, max_voxels=args.max_voxels, family=args.family,
    )
    if args.png:
        from .figures import plot_paths

        plot_paths(env, document, args.png)
    if args.json:
        json.dump(document, sys.stdout)
        sys.stdout.write("\n")
    else:
        _print_results(document)
    return EXIT_OK if all(r["found"] for r in document["results"]) else EXIT_NO_PATH


def _print_results(document: dict) -> None:
    grid = document["grid"]
    print(f"{document['environment']}: grid {grid['shape'][2]}x{grid['shape'][1]}x{grid['shape'][0]} "
          f"(resolution {grid['resolution']:g}), C-space {document['timings_ms']['cspace']:.1f} ms, "
          f"prepare {document['timings_ms']['prepare']:.1f} ms, search {document['timings_ms']['plan']:.1f} ms, "
          f"verification {document['timings_ms']['verify']:.1f} ms")
    width = max([10] + [len(r["planner"]) + 1 for r in document["results"]])
    print(f"{'planner':<{width}}{'found':>7}{'reconf.':>9}{'length':>10}{'rot. deg':>10}{'moves':>8}{'ms':>10}{'verified':>10}")
    for r in document["results"]:
        m = r["metrics"]
        if r["found"]:
            print(f"{r['planner']:<{width}}{'yes':>7}{m['reconfigurations']:>9}{m['length']:>10.2f}{m['rotation_deg']:>10.1f}"
                  f"{m['moves']:>8}{m['time_ms']:>10.2f}{str(r['verified']).lower():>10}")
        else:
            print(f"{r['planner']:<{width}}{'no':>7}  {r.get('reason') or ''}")


def cmd_cspace(args) -> int:
    from .core.cspace import build
    from .core.environment import load_environment
    from .core.grid import make_grid
    from .figures import plot_layer

    env = load_environment(args.environment)
    grid = make_grid(env, args.resolution, args.theta_steps, max_voxels=args.max_voxels)
    if not 0 <= args.layer < grid.nt:
        allowed = "must be 0 (this C-space has a single layer)" if grid.nt == 1 else \
            f"must be from 0 to {grid.nt - 1} for {grid.nt} θ-layers"
        raise InvalidInput("--layer", f"{allowed}, got {args.layer}")
    space = build(env, grid, args.mode)
    plot_layer(env, space, args.layer, args.png)
    print(f"wrote {args.png}: layer {args.layer} ({grid.theta_of(args.layer):g}°), free {100 * space.free_fraction()[args.layer]:.1f} %")
    return EXIT_OK


class _TenthsProgress:
    """Progress for a log or a pipe: one line at each tenth of the work (a bar is for terminals)."""

    def __init__(self, total: int, desc: str, unit: str, file):
        self.total, self.desc, self.unit, self.file = max(total, 1), desc, unit, file
        self.done, self.shown, self.postfix = 0, 0, ""

    def __enter__(self) -> "_TenthsProgress":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        self.postfix = text

    def update(self, count: int = 1) -> None:
        self.done += count
        tenth = min(10, self.done * 10 // self.total)
        if tenth > self.shown and self.file is not None:
            self.shown = tenth
            where = f" ({self.postfix})" if self.postfix else ""
            print(f"{self.desc}: {10 * tenth}% ({self.done}/{self.total} {self.unit}){where}", file=self.file, flush=True)


def _progress(total: int, desc: str, unit: str, quiet: bool):
    """A tqdm bar on a terminal, a line per tenth elsewhere, nothing when ``quiet``."""
    if quiet or not sys.stderr.isatty():
        return _TenthsProgress(total, desc, unit, None if quiet else sys.stderr)
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)


def cmd_bench(args) -> int:
    from . import bench
    from .core.environment import load_environment

    files = _environment_files(args.environments)
    environments = [load_environment(p) for p in files]
    if args.family == "classic":
        return _bench_classic(args, [env for env in environments if env.robot.kind == "point"])
    tasks = bench.make_tasks(environments, environment_ids=[str(p) for p in files], queries=args.queries, seed=args.seed,
                             resolutions=args.resolution or bench.DEFAULT_RESOLUTIONS, theta_steps=args.theta_steps,
                             verify=not args.no_verify)
    bench.warm_up()
    outputs = []
    with _progress(len(tasks) * args.queries, "bench", "queries", args.quiet) as bar:
        for task in tasks:
            bar.set_postfix_str(f"{task['environment']['name']} @ {task['resolution']:g}")
            outputs.append(bench.run_task(task, progress=bar.update))
    summary = bench.summarise(outputs)
    if args.out:
        _write_bench(Path(args.out), summary)
    return _emit(args, summary, lambda: bench.format_tables(summary), "bench.json, rows.csv, tables.csv")


def _bench_classic(args, environments) -> int:
    from . import bench_classic

    with _progress(len(environments), "bench classic", "maps", args.quiet) as bar:
        report = {"maps": bench_classic.run_maps(environments, queries=args.queries, seed=args.seed,
                                                 progress=lambda done: bar.update(1))}
    if args.grid_size:
        report["large_grid"] = bench_classic.run_large_grid(args.grid_size, repeats=args.repeats, seed=args.seed)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "classic.json").write_text(json.dumps(report, indent=1))
    return _emit(args, report, lambda: bench_classic.format_report(report), "classic.json")


def _emit(args, document: dict, table, written: str) -> int:
    """A benchmark's report: one JSON document with ``--json``, else its table and what ``--out`` got."""
    if args.json:
        json.dump(document, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(table())
        if args.out:
            print(f"wrote {args.out}/{written}")
    return EXIT_OK


def _write_bench(out: Path, summary: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(summary, indent=1))
    with (out / "rows.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(summary["rows"][0]) if summary["rows"] else ["planner"])
        writer.writeheader()
        writer.writerows(summary["rows"])
    with (out / "tables.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["metric", "planner", "mean", "max", "min", "std", "median", "n"])
        for metric, table in summary["tables"].items():
            for planner, row in table.items():
                writer.writerow([metric, planner, row["mean"], row["max"], row["min"], row["std"], row["median"], row["n"]])


def cmd_figures(args) -> int:
    """Plan every environment with all seven heuristics; write figures and result JSON."""
    from .core.cspace import build
    from .core.environment import load_environment
    from .core.grid import make_grid
    from .figures import plot_layer, plot_paths
    from .pipeline import run_plan

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    status = EXIT_OK
    for path in _environment_files(args.environments):
        env = load_environment(path)
        document = run_plan(env, ["all"], resolution=args.resolution, theta_steps=args.theta_steps, family="box_pushing")
        stem = path.stem
        (out / f"{stem}.json").write_text(json.dumps(document))
        plot_paths(env, document, out / f"{stem}-paths.png")
        grid = make_grid(env, args.resolution, args.theta_steps)
        plot_layer(env, build(env, grid), min(2, grid.nt - 1), out / f"{stem}-layer.png")
        found = [r for r in document["results"] if r["found"]]
        summary = ", ".join(f"{r['planner']} {r['metrics']['reconfigurations']}" for r in found)
        print(f"{stem}: reconfigurations {summary}; wrote {stem}-paths.png, {stem}-layer.png, {stem}.json")
        if len(found) != len(document["results"]):
            status = EXIT_NO_PATH
    print(f"figures in {out}/")
    return status


# --------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="planlab", description="Path planners for a pushed box and other robots.")
    sub = parser.add_subparsers(dest="command", required=True)

    def grid_options(p):
        p.add_argument("--resolution", type=float, help="world units per cell (default: the file's, else 1/200 of the longer side)")
        p.add_argument("--theta-steps", type=int, help="θ-layers over 360° (default: the file's, else 72)")
        p.add_argument("--mode", choices=("exact", "paper"), default="exact", help="C-space construction (default exact)")
        p.add_argument("--max-voxels", type=int, default=DEFAULT_MAX_VOXELS,
                       help=f"refuse grids larger than this (default {DEFAULT_MAX_VOXELS:,})")

    p = sub.add_parser("plan", help="plan one query with one or more planners")
    p.add_argument("environment")
    p.add_argument("--planner", action="extend", nargs="+",
                   help="planner ids (several after one flag, repeated, or comma-separated); 'all' (the default) "
                        "for every planner of the robot's kind")
    p.add_argument("--family", help="only this planner family's planners (`all` means theirs); e.g. box_pushing")
    grid_options(p)
    p.add_argument("--start", type=_configuration, help="X,Y,THETA (degrees); default the file's")
    p.add_argument("--goal", type=_configuration, help="X,Y,THETA (degrees); default the file's")
    p.add_argument("--seed", type=int, help="seed of WRN's random choices")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.add_argument("--png", help="write a figure of the paths")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("cspace", help="draw one θ-layer of the C-space")
    p.add_argument("environment")
    p.add_argument("--layer", type=int, required=True)
    p.add_argument("--png", required=True)
    grid_options(p)
    p.set_defaults(func=cmd_cspace)

    p = sub.add_parser("bench", help="the paper's experiment (Tables 1 and 2), or --family classic")
    p.add_argument("environments", nargs="*", help="environment files or folders (default environments/)")
    p.add_argument("--queries", type=int, default=20, help="random queries per environment and resolution")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resolution", type=float, action="extend", nargs="+",
                   help="one or more resolutions, after one flag or repeated (default 1.0 and 0.5)")
    p.add_argument("--theta-steps", type=int, default=72)
    p.add_argument("--out", help="folder for bench.json, rows.csv and tables.csv")
    p.add_argument("--json", action="store_true")
    p.add_argument("--no-verify", action="store_true", help="skip the independent verification of each path")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--family", choices=("box_pushing", "classic"), default="box_pushing",
                   help="box_pushing: the box-pushing paper's Tables 1-2 (default); classic: the survey's and the "
                        "chapter's planners for point and disc robots on the point-robot maps, and a large grid")
    p.add_argument("--grid-size", type=int, default=1000,
                   help="classic: cells along each side of the large random grid (0: none; default 1000)")
    p.add_argument("--repeats", type=int, default=5, help="classic: timed runs of each large-grid search (median)")
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("figures", help="plan every environment with all seven heuristics and draw them")
    p.add_argument("environments", nargs="*", help="environment files or folders (default environments/)")
    p.add_argument("--out", default="out")
    p.add_argument("--resolution", type=float)
    p.add_argument("--theta-steps", type=int)
    p.set_defaults(func=cmd_figures)

    # Listed here; its arguments are the workbench's own parser's (see main): argparse's
    # REMAINDER would not take leading options such as --api.
    sub.add_parser("workbench", help="the browser workbench (viser) for an API: --api URL [--host H] [--port P]",
                   add_help=False)

    try:
        from . import cli_service
    except ImportError:  # the service layer is optional for the core's own commands
        cli_service = None
    if cli_service is not None:
        cli_service.add_subcommands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["workbench"]:  # the workbench parses its own options (and loads viser only now)
        from planlab_workbench import cli_main

        return cli_main(argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InvalidInput as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `planlab plan ... --json | head`
        sys.stderr.close()
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
