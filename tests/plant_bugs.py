#!/usr/bin/env python3
"""Plant known bugs in a copy of the repository and check that the tests named for them catch them.

Issue 9 ("Tests that catch the bugs they are named for"): an audit planted four bugs and
found that the tests did not reliably catch them.  This script replays the audit against
the tests written since:

1. ``edge_half_segment`` — the +x translation edge is checked over half its segment
   (``seg_x`` at ±h/2 in ``core/cspace_kernels.py``), caught by ``tests/core/test_edges_exhaustive.py``;
2. ``astar_rr_seed_order`` — A*RR settles its seeds most-moves-first (``planners/box_pushing/astar.py``,
   ``astar_turns``), caught by ``tests/planners/test_astar_rr_exact.py``;
3. ``verify_end_poses`` — the verifier's translation sweep reduced to the two end poses
   (``core/verify.py``), caught by ``tests/core/test_verify.py``;
4. ``no_resubmit`` — nothing resubmitted at start-up (``service/app.py``,
   ``resubmit_unfinished``), caught by ``tests/service/test_startup_recovery.py``.

``--all`` adds variants of the same bugs planted elsewhere (the +y edge, ``swept`` alone,
``start()`` not calling the recovery).

For each run the tracked (and untracked, not ignored) files of the working tree are copied
to a fresh temporary directory (no ``__pycache__``, so no numba cache travels), the plant
is applied as an exact text substitution (the script fails if the text is not found exactly
once), and the tests are run with this repository's virtualenv, ``PYTHONPATH`` set to the
copy's ``backend`` and ``frontend`` (ahead of the editable install's finder, which only
answers when nothing on ``sys.path`` does) and ``NUMBA_CACHE_DIR`` set to a fresh
directory.  A small pytest plugin records which files the ``planlab`` modules and the tests
were loaded from, and the run counts only if all of them lie in the copy.  First a copy
without a plant runs all the tests, which must pass.

``--head`` copies the commit HEAD instead (``git archive``), leaving out uncommitted edits of
the working tree (other people's work in progress, say).

Exit status 0 when the clean copy passes and every plant is caught; 1 otherwise; 2 when the
script itself cannot do its work (a plant's text not found, planlab imported from elsewhere).
Run from anywhere: ``python tests/plant_bugs.py [--plant NAME ...] [--all] [--head] [--keep] [-v]``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PYTHON = ROOT / ".venv" / "bin" / "python"


@dataclass(frozen=True)
class Plant:
    name: str
    description: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    variant: bool = False  # only with --all
    #: How many times ``old`` occurs (every copy is planted: the C-space build's serial
    #: reference path and its per-layer kernel both rasterise the edges).
    occurrences: int = 1


PLANTS = [
    Plant(
        "edge_half_segment",
        "the +x translation edge checked over half its segment (seg_x at ±h/2)",
        "backend/planlab/core/cspace_kernels.py",
        "    seg_x = np.array([[-h, 0.0], [h, 0.0]])\n",
        "    seg_x = np.array([[-h / 2, 0.0], [h / 2, 0.0]])\n",
        ("tests/core/test_edges_exhaustive.py",),
        occurrences=2,
    ),
    Plant(
        "astar_rr_seed_order",
        "A*RR settles its seeds most-moves-first (the tie-break on moves broken)",
        "backend/planlab/planners/box_pushing/astar.py",
        '        seeds = seeds[:n_seeds][np.argsort(moves_keys, kind="mergesort")]\n',
        '        seeds = seeds[:n_seeds][np.argsort(-moves_keys, kind="mergesort")]\n',
        ("tests/planners/test_astar_rr_exact.py",),
    ),
    Plant(
        "verify_end_poses",
        "the verifier's translation sweep reduced to the two end poses",
        "backend/planlab/core/verify.py",
        "        start = [a[still]]\n"
        "        end = [np.column_stack([b[still, :2], a[still, 2]])]\n"
        "        clearance = [np.full(int(still.sum()), self.clearance)]\n"
        "        moves = [move[still]]\n",
        "        at_end = np.column_stack([b[still, :2], a[still, 2]])\n"
        "        start = [a[still], at_end]\n"
        "        end = [a[still], at_end]\n"
        "        clearance = [np.full(2 * int(still.sum()), self.clearance)]\n"
        "        moves = [move[still], move[still]]\n",
        ("tests/core/test_verify.py",),
    ),
    Plant(
        "no_resubmit",
        "nothing resubmitted at start-up (resubmit_unfinished finds no unfinished job)",
        "backend/planlab/service/app.py",
        "        for job in self.store.unfinished_jobs():\n",
        "        for job in []:\n",
        ("tests/service/test_startup_recovery.py",),
    ),
    # variants: the same bugs, planted elsewhere
    Plant(
        "edge_y_half_segment",
        "the +y translation edge checked over half its segment (seg_y at ±h/2)",
        "backend/planlab/core/cspace_kernels.py",
        "    seg_y = np.array([[0.0, -h], [0.0, h]])\n",
        "    seg_y = np.array([[0.0, -h / 2], [0.0, h / 2]])\n",
        ("tests/core/test_edges_exhaustive.py",),
        occurrences=2,
        variant=True,
    ),
    Plant(
        "swept_end_poses",
        "PathVerifier.swept alone reduced to the two end poses (verify() untouched)",
        "backend/planlab/core/verify.py",
        "        return self._covers(np.array([a[:3]], dtype=float), np.array([b[:3]], dtype=float), np.zeros(1, dtype=np.int64))\n",
        "        ends = np.array([a[:3], b[:3]], dtype=float)\n"
        "        return self._covers(ends, ends, np.zeros(2, dtype=np.int64))\n",
        ("tests/core/test_verify.py",),
        variant=True,
    ),
    Plant(
        "start_skips_recovery",
        "Service.start() no longer calls resubmit_unfinished",
        "backend/planlab/service/app.py",
        "        self.executor.start(self)\n        self.resubmit_unfinished()\n",
        "        self.executor.start(self)\n",
        ("tests/service/test_startup_recovery.py",),
        variant=True,
    ),
]

#: Loaded into the pytest run with ``-p``: records where planlab and the tests came from.
PROBE = textwrap.dedent('''
    import json, os, sys

    def pytest_sessionfinish(session, exitstatus):
        modules = {name: getattr(module, "__file__", None) for name, module in list(sys.modules.items())
                   if name.split(".")[0] in ("planlab", "planlab_workbench")}
        tests = sorted({str(item.path) for item in session.items})
        with open(os.environ["PLANT_BUGS_PROBE_FILE"], "w") as out:
            json.dump({"modules": modules, "tests": tests}, out)
''')


class PlantError(RuntimeError):
    pass


def tracked_files(root: Path) -> list[str]:
    """The working tree's files git knows of or would add (tracked, and untracked but not ignored)."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=root, check=True, capture_output=True).stdout
    names = sorted({name for name in out.decode().split("\0") if name})
    return [n for n in names if "__pycache__" not in n.split("/") and not n.endswith((".nbi", ".nbc", ".pyc"))]


def copy_head(root: Path, target: Path) -> int:
    """The files of the commit HEAD (``git archive``), without the working tree's changes."""
    import io
    import tarfile

    archive = subprocess.run(["git", "archive", "--format=tar", "HEAD"], cwd=root, check=True, capture_output=True).stdout
    target.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        members = [m for m in tar.getmembers() if m.isfile() and "__pycache__" not in m.name.split("/")]
        tar.extractall(target, members=members, filter="data")
    return len(members)


def copy_tree(root: Path, target: Path) -> int:
    count = 0
    for name in tracked_files(root):
        source = root / name
        if not source.is_file():  # deleted in the working tree, or a submodule
            continue
        destination = target / name
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, destination)
        count += 1
    return count


def apply(plant: Plant, tree: Path) -> None:
    path = tree / plant.path
    text = path.read_text()
    found = text.count(plant.old)
    if found != plant.occurrences:
        raise PlantError(f"plant {plant.name}: the text to replace occurs {found} times in {plant.path} "
                         f"(expected {plant.occurrences}):\n{plant.old}")
    path.write_text(text.replace(plant.old, plant.new))
    if plant.new not in path.read_text():
        raise PlantError(f"plant {plant.name}: the planted text is not in {plant.path} after the substitution")


@dataclass
class Outcome:
    label: str
    returncode: int
    failed: list[str]
    passed: int
    seconds: float
    output: str


def run_tests(tree: Path, scratch: Path, tests: tuple[str, ...], python: Path, verbose: bool) -> Outcome:
    plugin_dir = scratch / "probe"
    plugin_dir.mkdir()
    (plugin_dir / "planlab_plant_probe.py").write_text(PROBE)
    cache = scratch / "numba-cache"
    cache.mkdir()
    probe = scratch / "probe.json"
    env = dict(os.environ)
    env.update(
        PYTHONPATH=os.pathsep.join([str(tree / "backend"), str(tree / "frontend"), str(plugin_dir)]),
        NUMBA_CACHE_DIR=str(cache),
        PLANT_BUGS_PROBE_FILE=str(probe),
        PYTHONDONTWRITEBYTECODE="1",
    )
    command = [str(python), "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", "-p", "planlab_plant_probe",
               "--timeout", "600", *tests]
    started = time.perf_counter()
    process = subprocess.run(command, cwd=tree, env=env, capture_output=True, text=True, timeout=1800)
    seconds = time.perf_counter() - started
    output = process.stdout + process.stderr
    if verbose:
        print(textwrap.indent(output.rstrip(), "    | "))
    where = check_probe(probe, tree, tests, output)
    print(f"    planlab imported from {where['planlab']} ({where['count']} planlab modules, all in the copy)", flush=True)
    failed = [line.split()[1] for line in output.splitlines() if line.startswith("FAILED ")]
    passed = 0
    for line in output.splitlines():
        words = line.replace(",", " ").split()
        if "passed" in words and words.index("passed") > 0:
            try:
                passed = int(words[words.index("passed") - 1])
            except ValueError:
                pass
    return Outcome("", process.returncode, failed, passed, seconds, output)


def check_probe(probe: Path, tree: Path, tests: tuple[str, ...], output: str) -> dict:
    """The run imported planlab from the copy, and ran the copy's tests, or it does not count."""
    if not probe.exists():
        raise PlantError("the pytest run left no probe record (did it start?):\n" + output[-3000:])
    record = json.loads(probe.read_text())
    modules = record["modules"]
    if "planlab" not in modules:
        raise PlantError("the pytest run never imported planlab")
    outside = {name: file for name, file in modules.items()
               if file is not None and not Path(file).resolve().is_relative_to(tree.resolve())}
    if outside:
        raise PlantError(f"planlab modules came from outside the copy {tree}: {outside}")
    ran = {Path(t).resolve() for t in record["tests"]}
    wanted = {(tree / t).resolve() for t in tests}
    if not ran or not ran <= wanted or not wanted <= ran:
        raise PlantError(f"the run collected {sorted(map(str, ran))}, expected exactly {sorted(map(str, wanted))}")
    return {"planlab": modules["planlab"], "count": len(modules)}


def one_run(label: str, plant: Plant | None, tests: tuple[str, ...], args) -> Outcome:
    scratch = Path(tempfile.mkdtemp(prefix=f"planlab-plant-{label}-"))
    tree = scratch / "repo"
    try:
        copied = copy_head(ROOT, tree) if args.head else copy_tree(ROOT, tree)
        if plant is not None:
            apply(plant, tree)
        print(f"[{label}] {copied} files {'of HEAD' if args.head else 'of the working tree'} copied to {tree}" + (f"; planted in {plant.path}" if plant else "; no plant"),
              flush=True)
        outcome = run_tests(tree, scratch, tests, args.python, args.verbose)
        outcome.label = label
        return outcome
    finally:
        if args.keep:
            print(f"[{label}] kept {scratch}")
        else:
            shutil.rmtree(scratch, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Plant the bugs of issue 9 in copies of the repository and check that the new tests catch them.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="plants (--list for their files and tests):\n" + "\n".join(
            f"  {p.name:22} {p.description}{' (variant: with --all)' if p.variant else ''}" for p in PLANTS))
    parser.add_argument("--plant", action="append", choices=[p.name for p in PLANTS], metavar="NAME",
                        help="run only this plant (repeatable); default: the four of the audit")
    parser.add_argument("--all", action="store_true", help="also the variants planted elsewhere")
    parser.add_argument("--no-clean", action="store_true", help="skip the run of the unplanted copy")
    parser.add_argument("--list", action="store_true", help="list the plants and exit")
    parser.add_argument("--head", action="store_true",
                        help="copy the commit HEAD instead of the working tree (others' uncommitted edits left out)")
    parser.add_argument("--keep", action="store_true", help="keep the temporary copies")
    parser.add_argument("-v", "--verbose", action="store_true", help="show pytest's output")
    parser.add_argument("--python", type=Path, default=DEFAULT_PYTHON if DEFAULT_PYTHON.exists() else Path(sys.executable),
                        help="the interpreter with planlab's dependencies (default: %(default)s)")
    args = parser.parse_args(argv)

    if args.list:
        for p in PLANTS:
            print(f"{p.name:22} {p.path}: {p.description}{' [variant]' if p.variant else ''}\n{'':22} tests: {', '.join(p.tests)}")
        return 0
    chosen = [p for p in PLANTS if (p.name in args.plant if args.plant else (args.all or not p.variant))]
    for p in chosen:  # every plant's text must be in the source before anything runs
        apply(p, _scratch_copy_of(p.path, args.head))
    rows = []
    ok = True
    if not args.no_clean:
        tests = tuple(dict.fromkeys(t for p in PLANTS for t in p.tests))
        outcome = one_run("clean", None, tests, args)
        good = outcome.returncode == 0
        ok &= good
        rows.append(("clean copy", "passed" if good else f"FAILED (pytest exit {outcome.returncode})",
                     f"{outcome.passed} passed, {len(outcome.failed)} failed", outcome))
    for plant in chosen:
        outcome = one_run(plant.name, plant, plant.tests, args)
        if outcome.returncode == 1 and outcome.failed:
            verdict = "caught"
        elif outcome.returncode == 0:
            verdict, ok = "NOT caught", False
        else:
            verdict, ok = f"ERROR (pytest exit {outcome.returncode})", False
        rows.append((plant.name, verdict, f"{len(outcome.failed)} of {len(outcome.failed) + outcome.passed} tests failed",
                     outcome))
        if verdict != "caught" and not args.verbose:
            print(textwrap.indent(outcome.output[-4000:].rstrip(), "    | "))
    print("\nsummary")
    for name, verdict, counts, outcome in rows:
        print(f"  {name:22} {verdict:12} {counts:28} {outcome.seconds:6.1f} s")
        for test in outcome.failed if name != "clean copy" else []:
            print(f"  {'':22}   failed: {test.split('::', 1)[1]}")
        if name == "clean copy" and outcome.failed:
            for test in outcome.failed:
                print(f"  {'':22}   failed: {test}")
    clean = "" if args.no_clean else ", the clean copy passes"
    print(f"all {len(chosen)} plant{'s' if len(chosen) != 1 else ''} caught{clean}" if ok else "FAILURE: a plant was not caught, or the clean copy fails")
    return 0 if ok else 1


def _scratch_copy_of(relative: str, head: bool) -> Path:
    """A temporary tree holding only ``relative`` (from HEAD or the working tree), to check a plant's text early."""
    scratch = Path(tempfile.mkdtemp(prefix="planlab-plant-check-"))
    (scratch / relative).parent.mkdir(parents=True, exist_ok=True)
    if head:
        content = subprocess.run(["git", "show", f"HEAD:{relative}"], cwd=ROOT, check=True, capture_output=True).stdout
        (scratch / relative).write_bytes(content)
    else:
        shutil.copy2(ROOT / relative, scratch / relative)
    import atexit

    atexit.register(shutil.rmtree, scratch, True)
    return scratch


if __name__ == "__main__":
    try:
        sys.exit(main())
    except PlantError as error:
        print(f"plant_bugs: {error}", file=sys.stderr)
        sys.exit(2)
