"""Every command line that README.md, docs/*.md or a ``--help`` shows is run here as a subprocess, as written.

How (what counts as a command is in ``doccommands.py``):

* Examples -- ``sh``/``bash``/``shell``/``console`` blocks, the concrete lines of plain blocks,
  ``python`` blocks -- run as written, each block as one script (``bash -e -o pipefail``, or
  ``python FILE``), from a scratch directory that looks like the repository's root to them
  (``environments/``, ``benchmarks/`` and ``.venv`` are symlinks), with ``.venv/bin`` first on
  PATH: what a user who activated the venv has (the README's quick start says so).
* The one substitution: the documented ports. In a command that talks to the API,
  ``8000`` becomes the port of the test's API server; in a command that starts a server,
  ``8000`` and ``8080`` become free ports of its own. Nothing else in a command is changed.
* Servers (``planlab serve``, ``planlab api``, ``planlab workbench``) start as subprocesses on
  free ports, are waited for (``/readyz``, the page), exercised, then stopped. One
  ``planlab serve`` -- the first one the docs show -- answers every REST example (curl and
  Python), in a temporary data directory.
* An example must run as written: a placeholder (``ENV_ID``, ``JOB_ID``) in a shell block fails.
  A REST example fails when it prints an error body (``curl -s`` exits 0 on a 4xx).
* Synopses (``planlab plan ENV.json [--planner ID ...]``) and inline references in the prose
  (``planlab plan --json``) are checked against argparse: every flag shown is in that
  command's ``--help``. A synopsis whose optional parts are all concrete values is run as well,
  with all of them. Every subcommand ``planlab --help`` lists answers ``--help``, and has a
  documented example that runs here.
* What cannot run here is in ``CLASSIFIED``, with the reason and the check that runs instead.
  A command that is neither run nor classified fails ``test_every_command_is_run_or_classified``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

sys.path.insert(0, str(Path(__file__).parent))  # for ``doccommands``, whatever the import mode

import doccommands as dc  # noqa: E402

ROOT = dc.ROOT
VENV_BIN = ROOT / ".venv" / "bin"
#: bounds on a subprocess: none of them is a time measurement
SCRIPT_TIMEOUT_S = 240
SERVER_START_TIMEOUT_S = 150
ERROR_BODY = re.compile(r'"error"\s*:\s*\{|"detail"\s*:')  # planlab's error body, or FastAPI's (e.g. an unknown route)
SERVER_PROGRAMS = {("planlab", "serve"), ("planlab", "api"), ("planlab", "workbench"), ("python", "-m", "planlab_workbench")}


# --------------------------------------------------------------------------- running like a user


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def user_environment(data_dir: Path) -> dict[str, str]:
    """The environment of a user who activated the venv: no planlab settings of the test runner's."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PLANLAB_") and k not in ("DATABASE_URL", "PYTHONPATH")}
    env.update(PATH=f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}", VIRTUAL_ENV=str(ROOT / ".venv"),
               PLANLAB_DATA_DIR=str(data_dir), PYTHONUNBUFFERED="1")
    return env


@dataclass
class Context:
    workdir: Path
    env: dict[str, str]


@pytest.fixture(scope="module")
def context(tmp_path_factory) -> Context:
    workdir = tmp_path_factory.mktemp("docs-root")
    for name in ("environments", "benchmarks", ".venv"):
        (workdir / name).symlink_to(ROOT / name)
    return Context(workdir, user_environment(tmp_path_factory.mktemp("docs-data")))


def run(argv: list[str], ctx: Context, *, cwd: Path | None = None, env: dict | None = None,
        timeout: float = SCRIPT_TIMEOUT_S) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(argv, cwd=cwd or ctx.workdir, env=env or ctx.env, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired as error:
        pytest.fail(f"{argv!r} did not end within {timeout} s; if it is a server or a long job, "
                    f"classify it in CLASSIFIED of {Path(__file__).name}\nstdout: {error.stdout}\nstderr: {error.stderr}")


def run_shell(script: str, ctx: Context) -> subprocess.CompletedProcess:
    return run(["bash", "-e", "-o", "pipefail", "-x", "-c", script], ctx)


def run_python(source: str, ctx: Context, name: str) -> subprocess.CompletedProcess:
    path = ctx.workdir / ("example_" + re.sub(r"\W", "_", name) + ".py")
    path.write_text(source)
    return run(["python", path.name], ctx)


def explain(proc: subprocess.CompletedProcess, what: str) -> str:
    return f"{what} exited {proc.returncode}\n--- stdout\n{proc.stdout[-4000:]}\n--- stderr\n{proc.stderr[-4000:]}"


def wait_until(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.3)
    pytest.fail(f"{what} within {timeout} s")


class Server:
    """A documented server command, started as a subprocess (its own process group) on free ports."""

    def __init__(self, command: dc.Command, ctx: Context, data_dir: Path, api_port: int, workbench_port: int,
                 **settings: str):
        self.command, self.api_port, self.workbench_port = command, api_port, workbench_port
        self.text = dc.substitute_ports(command.text, api_port, workbench_port)
        self.log = data_dir / "server.log"
        data_dir.mkdir(parents=True, exist_ok=True)
        env = dict(ctx.env, PLANLAB_DATA_DIR=str(data_dir), **settings)
        with self.log.open("wb") as out:
            self.process = subprocess.Popen(["bash", "-c", self.text], cwd=ctx.workdir, env=env, stdout=out,
                                            stderr=subprocess.STDOUT, start_new_session=True)

    def answers(self, url: str) -> bool:
        if self.process.poll() is not None:
            pytest.fail(f"`{self.text}` ({self.command.where}) exited {self.process.returncode}:\n{self.log.read_text()[-4000:]}")
        try:
            return httpx.get(url, timeout=3).status_code == 200
        except httpx.TransportError:
            return False

    def wait_for(self, url: str) -> None:
        wait_until(lambda: self.answers(url), SERVER_START_TIMEOUT_S, f"`{self.text}` ({self.command.where}) to answer {url}")

    def stop(self) -> None:
        for sig, grace in ((signal.SIGTERM, 20), (signal.SIGKILL, 5)):
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                return
            try:
                self.process.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                continue


# --------------------------------------------------------------------------- what cannot run here


def _make_dry_run(target: str, expected: str) -> Callable:
    def check(text: str, ctx: Context) -> None:
        proc = run(["make", "-n", target], ctx, cwd=ROOT)
        assert proc.returncode == 0, explain(proc, f"make -n {target}")
        assert expected in proc.stdout, f"`make -n {target}` does not run `{expected}`:\n{proc.stdout}"
    return check


def _docker_compose(*args: str) -> Callable:
    def check(text: str, ctx: Context) -> None:
        command = shutil.which("docker-compose")
        if command is None:
            reason = "docker-compose is not installed (apt-get install docker-compose, as .ci/run does)"
            (pytest.fail if os.environ.get("CI", "").lower() in ("1", "true", "yes") else pytest.skip)(reason)
        proc = run([command, *args], ctx, cwd=ROOT)
        assert proc.returncode == 0, explain(proc, f"docker-compose {' '.join(args)}")
        services = run([command, "config", "--services"], ctx, cwd=ROOT).stdout.split()
        for scaled in re.findall(r"--scale (\w+)=", text):
            assert scaled in services, f"`{text}` scales `{scaled}`, not a service of docker-compose.yml: {services}"
    return check


def _dask_api(text: str, ctx: Context) -> None:
    """The argv parses with planlab's own parser and the executor setting is the Dask one."""
    words = dc.command_words(text)
    settings = dict(w.split("=", 1) for w in words if dc._ASSIGNMENT.match(w))
    argv = [w for w in words if not dc._ASSIGNMENT.match(w)][1:]
    probe = ("import sys; from planlab.cli import build_parser; from planlab.service import Settings; "
             "build_parser().parse_args(sys.argv[1:]); print(Settings.from_env().executor)")
    proc = run(["python", "-c", probe, *argv], ctx, env={**ctx.env, **settings})
    assert proc.returncode == 0, explain(proc, f"parsing `{text}`")
    assert proc.stdout.strip() == settings["PLANLAB_EXECUTOR"]


def _flags_in_help(text: str, ctx: Context) -> None:
    check_flags(dc.Command("", 0, text, "inline"), ctx)


def _help_runs(*argv: str) -> Callable:
    def check(text: str, ctx: Context) -> None:
        proc = run(list(argv), ctx)
        assert proc.returncode == 0, explain(proc, " ".join(argv))
    return check


def _makefile_has(fragment: str) -> Callable:
    def check(text: str, ctx: Context) -> None:
        assert fragment in (ROOT / "Makefile").read_text(), f"the Makefile no longer runs `{fragment}`"
    return check


@dataclass(frozen=True)
class Classified:
    reason: str
    check: Callable[[str, Context], None]


#: Command lines the docs show that this test does not run as written: why, and what it checks instead.
CLASSIFIED: dict[str, Classified] = {
    "make run": Classified(
        "a server on the fixed ports 8000 and 8080, which a test cannot assume free; it is `planlab serve`, "
        "and the documented `planlab serve --port 8000 --workbench-port 8080` runs here on free ports",
        _make_dry_run("run", ".venv/bin/planlab serve")),
    "make test": Classified(
        "the whole suite, this file included (it would recurse); .ci/run runs it on a fresh clone",
        _make_dry_run("test", ".venv/bin/python -m pytest -q")),
    "docker compose up --build --scale worker=8": Classified(
        "needs a Docker engine, which the test machine has not; the compose file is checked without one",
        _docker_compose("-f", "docker-compose.yml", "config", "-q")),
    "docker-compose config -q": Classified(
        "run as written in the repository's root (where docker-compose.yml is); skipped, with that reason, "
        "only where docker-compose is not installed",
        _docker_compose("config", "-q")),
    "PLANLAB_EXECUTOR=dask://HOST:8786 planlab api": Classified(
        "needs the reader's Dask cluster (HOST); tests/service/test_dask.py runs the Dask executor on a local "
        "cluster. Here the argv parses with planlab's parser and the setting reaches Settings",
        _dask_api),
    "PLANLAB_EXECUTOR=dask://10.0.0.5:8786 planlab api --host 127.0.0.1 --port 8000": Classified(
        "needs the reader's Dask cluster at 10.0.0.5; as above", _dask_api),
    ".venv/bin/python benchmarks/speed.py --queries 10 --repeats 5": Classified(
        "a wall-clock benchmark that takes minutes (tests never assert on time); its flags are checked "
        "against `benchmarks/speed.py --help`", _flags_in_help),
    "pip install -e '.[dev]'": Classified(
        "what `make` runs on a fresh machine (network, writes .venv); checked in the Makefile's recipe",
        _makefile_has("pip install --quiet -e '.[dev]'")),
    "apt-get install -y chromium": Classified(
        "a system package (root, network); `make browser` runs it on a fresh machine",
        _makefile_has("apt-get install -y -qq chromium")),
    "dask scheduler": Classified(
        "starts the reader's cluster (a long-running server); the command exists in the venv",
        _help_runs("dask", "scheduler", "--help")),
    "dask worker tcp://HOST:PORT": Classified(
        "joins the reader's cluster at HOST:PORT; the command exists in the venv",
        _help_runs("dask", "worker", "--help")),
}


# --------------------------------------------------------------------------- what the docs show


COMMANDS = dc.all_commands()
BLOCKS = dc.all_blocks()


def handling(command: dc.Command) -> str:
    """How this test handles a documented command (an 'error: ...' fails the inventory)."""
    if command.text in CLASSIFIED:
        return "classified"
    words = command.words
    if command.source == "inline":
        if command.program == "planlab":
            return "reference"  # prose: flags checked against --help
        if command.program == "make" and len(words) == 2:
            return "make target"  # prose: the target exists
        return "error: an inline command that is neither run nor classified"
    if command.source == "shell":
        if dc.placeholders(command.text):
            return (f"error: placeholders {dc.placeholders(command.text)} make it not runnable as written "
                    "(capture ids in shell variables, e.g. ENV=$(curl ... | python3 -c ...))")
        return "server" if dc.subcommand(words) in SERVER_PROGRAMS else "run"
    if command.is_template:
        instance = dc.instantiate(command.text)
        if instance and dc.subcommand(dc.command_words(instance)) in SERVER_PROGRAMS:
            return "template, run as a server with every option"
        return "template" if not instance else "error: a synopsis with concrete options that is not a server"
    return "server" if dc.subcommand(words) in SERVER_PROGRAMS else "run"


def _id(item) -> str:
    return item.where


def run_lines(block: dc.Block) -> list[dc.Command]:
    return [c for c in COMMANDS if c.block == block and handling(c) == "run"]


SCRIPT_BLOCKS = [b for b in BLOCKS if run_lines(b)]
PYTHON_BLOCKS = [b for b in BLOCKS if b.language in dc.PYTHON_LANGUAGES]
SERVERS = [c for c in COMMANDS if handling(c).startswith(("server", "template, run"))]
SHARED_SERVE = next((c for c in SERVERS if dc.subcommand(c.words) == ("planlab", "serve")), None)
def first_of_each(commands: list[dc.Command]) -> list[dc.Command]:
    """One test per distinct command line (the first place that shows it)."""
    return list({c.text: c for c in reversed(commands)}.values())[::-1]


FLAG_CHECKED = first_of_each([c for c in COMMANDS
                              if handling(c) in ("reference", "template", "template, run as a server with every option")])


def test_every_command_is_run_or_classified():
    problems = [f"{c.where}: `{c.text}`: {handling(c)[7:]}" for c in COMMANDS if handling(c).startswith("error")]
    languages = dc.SHELL_LANGUAGES | dc.PYTHON_LANGUAGES | dc.DATA_LANGUAGES | {""}
    problems += [f"{b.where}: a ```{b.language} block: a language this test does not know" for b in BLOCKS
                 if b.language not in languages]
    shown = {c.text for c in COMMANDS}
    problems += [f"CLASSIFIED lists `{text}`, which no document shows any more: drop it" for text in CLASSIFIED
                 if text not in shown]
    assert not problems, ("documented commands that this test neither runs nor classifies -- make them run as "
                          f"written, or classify them in CLASSIFIED of {Path(__file__).name} with the reason:\n"
                          + "\n".join(problems))
    assert SHARED_SERVE is not None, "the docs show no `planlab serve` command line to run the REST examples against"


# --------------------------------------------------------------------------- synopses and --help

_HELP: dict[tuple[str, ...], set[str]] = {}


def help_flags(prefix: tuple[str, ...], ctx: Context) -> set[str]:
    if prefix not in _HELP:
        proc = run([*prefix, "--help"], ctx, timeout=60)
        assert proc.returncode == 0, explain(proc, f"`{' '.join(prefix)} --help`")
        _HELP[prefix] = set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", proc.stdout))
    return _HELP[prefix]


def check_flags(command: dc.Command, ctx: Context) -> None:
    prefix = dc.subcommand(command.words)
    unknown = [flag for flag in command.flags if flag not in help_flags(prefix, ctx)]
    assert not unknown, f"{command.where}: `{command.text}` shows {unknown}, which `{' '.join(prefix)} --help` has not"


@pytest.mark.parametrize("command", FLAG_CHECKED, ids=_id)
def test_synopsis_flags_exist(command, context):
    check_flags(command, context)


def test_help_of_every_subcommand_and_a_documented_run_of_each(context):
    top = run(["planlab", "--help"], context)
    assert top.returncode == 0, explain(top, "planlab --help")
    subcommands = re.search(r"\{([\w,-]+)\}", top.stdout).group(1).split(",")
    # `planlab --help` shows synopses in its one-line helps (e.g. "workbench ... --api URL [--host H]")
    listing = top.stdout.split("positional arguments:", 1)[1].split("options:", 1)[0]
    entries = re.split(r"\n    (?=\S)", listing)
    problems = []
    for name in subcommands:
        try:
            flags = help_flags(("planlab", name), context)
        except AssertionError as error:
            problems.append(str(error))
            continue
        entry = next((e for e in entries if e.split()[:1] == [name]), "")
        problems += [f"`planlab --help` shows `{flag}` for `planlab {name}`, whose --help has not"
                     for flag in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", entry) if flag not in flags]
    examples = {dc.subcommand(c.words if handling(c) != "template, run as a server with every option"
                              else dc.command_words(dc.instantiate(c.text)))
                for c in COMMANDS if handling(c) in ("run", "server", "template, run as a server with every option")}
    problems += [f"`planlab {name}` has no documented example that this test runs: add one to README.md or docs/"
                 for name in subcommands if ("planlab", name) not in examples]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("text", [t for t in CLASSIFIED if t in {c.text for c in COMMANDS}])
def test_classified_command(text, context):
    CLASSIFIED[text].check(text, context)


@pytest.mark.parametrize("command", first_of_each([c for c in COMMANDS if handling(c) == "make target"]), ids=_id)
def test_make_target_exists(command, context):
    proc = run(["make", "-n", command.words[1]], context, cwd=ROOT)
    assert proc.returncode == 0, explain(proc, f"{command.where}: `make -n {command.words[1]}`")


# --------------------------------------------------------------------------- examples without a server


def _script(block: dc.Block) -> str:
    return "\n".join(c.text for c in run_lines(block))


@pytest.mark.parametrize("block", [b for b in SCRIPT_BLOCKS if not dc.uses_api(b.text)], ids=_id)
def test_shell_example(block, context):
    proc = run_shell(_script(block), context)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, explain(proc, f"the example at {block.where}")


@pytest.mark.parametrize("block", [b for b in PYTHON_BLOCKS if not dc.uses_api(b.text)], ids=_id)
def test_python_example(block, context):
    proc = run_python(block.text, context, block.where)
    assert proc.returncode == 0, explain(proc, f"the Python example at {block.where}")


# --------------------------------------------------------------------------- servers and the REST examples


@pytest.fixture(scope="module")
def served(context, tmp_path_factory):
    """The first `planlab serve` the docs show, on free ports: the API of every REST example."""
    server = Server(SHARED_SERVE, context, tmp_path_factory.mktemp("serve"), free_port(), free_port())
    try:
        server.wait_for(f"http://127.0.0.1:{server.api_port}/readyz")
        yield server
    finally:
        server.stop()


def test_serve_as_documented(served):
    environments = httpx.get(f"http://127.0.0.1:{served.api_port}/environments", timeout=10).json()
    assert environments["total"] >= len(list((ROOT / "environments").glob("*.json"))), environments
    served.wait_for(f"http://127.0.0.1:{served.workbench_port}/")


@pytest.mark.parametrize("block", [b for b in SCRIPT_BLOCKS if dc.uses_api(b.text)], ids=_id)
def test_rest_shell_example(block, served, context):
    if shutil.which("curl") is None:
        pytest.fail("the REST examples use curl, which is not installed: apt-get install curl")
    script = _script(block)
    proc = run_shell(dc.substitute_ports(script, served.api_port, served.workbench_port), context)
    assert proc.returncode == 0, explain(proc, f"the example at {block.where}")
    assert not ERROR_BODY.search(proc.stdout), explain(proc, f"the example at {block.where} got an error answer;")
    for name in re.findall(r"curl [^\n]*?-o (\S+)", script):  # what curl wrote to a file is no error answer either
        written = (context.workdir / name).read_bytes()
        assert written and not ERROR_BODY.search(written[:2000].decode("latin-1")), f"{block.where}: {name}: {written[:500]!r}"


@pytest.mark.parametrize("block", [b for b in PYTHON_BLOCKS if dc.uses_api(b.text)], ids=_id)
def test_rest_python_example(block, served, context):
    source = dc.substitute_ports(block.text, served.api_port, served.workbench_port)
    proc = run_python(source, context, block.where)
    assert proc.returncode == 0, explain(proc, f"the Python example at {block.where}")


@pytest.mark.parametrize("command", [c for c in SERVERS if c.text != SHARED_SERVE.text], ids=_id)
def test_server_command(command, served, context, tmp_path):
    if handling(command).startswith("template"):
        command = dc.Command(command.doc, command.line, dc.instantiate(command.text), command.source, command.block)
    starts_api = dc.subcommand(command.words) in {("planlab", "serve"), ("planlab", "api")}
    api_port = free_port() if starts_api else served.api_port
    # a second API beside the shared one: one worker is enough to answer, and spares the machine's cores
    server = Server(command, context, tmp_path / "data", api_port, free_port(), PLANLAB_WORKERS="1")
    try:
        if starts_api:
            server.wait_for(f"http://127.0.0.1:{api_port}/readyz")
            planners = httpx.get(f"http://127.0.0.1:{api_port}/planners", timeout=10).json()
            assert {p["id"] for p in planners} >= {"astar_rr", "rg"}, planners
        else:  # a workbench of the shared API
            server.wait_for(f"http://127.0.0.1:{server.workbench_port}/")
    finally:
        server.stop()
