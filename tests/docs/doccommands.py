"""Mechanical extraction of the command lines that README.md and docs/*.md show.

What counts as a command, by where it is written:

* a fenced ``sh``/``bash``/``shell`` block: every line that is not a comment (a trailing
  ``\\`` continues the command on the next line); a ``console`` block: the lines after a
  ``$ `` prompt.  These are examples: each block runs as one script, as written.
* a fenced ``python`` block: one program, run as written.
* a fenced block without a language: the lines whose first word is a known program
  (``planlab``, ``python``, ``make``, ``curl``, ...); an indented line continues the one
  above.  These may be synopses (templates) as well as examples.
* an inline code span in the prose whose first word is a known program: a reference,
  not an example (``the `planlab plan --json` document``).

A synopsis (template) is a line with ``[optional]`` parts, ``a|b`` alternatives, ``...`` or
an upper-case placeholder (``ENV.json``, ``URL``, ``P``).  Spans that only set variables
(``PLANLAB_EXECUTOR=local``) are settings, not commands.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

SHELL_LANGUAGES = {"sh", "bash", "shell", "console"}
PYTHON_LANGUAGES = {"python", "py"}
DATA_LANGUAGES = {"json"}  # data, not commands (the environment file, the --json document)
PROGRAMS = {"planlab", "python", "python3", "make", "curl", "docker", "docker-compose", "dask", "pip", "apt-get"}
#: upper-case words that are not placeholders
NOT_PLACEHOLDERS = {"GET", "POST", "PUT", "DELETE", "PATCH"}
_PLACEHOLDER = re.compile(r"(?<![\w$.{-])([A-Z][A-Z0-9_]*)(?![\w(=])")
_ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")
_FLAG = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")


@dataclass(frozen=True)
class Block:
    doc: str  # path relative to the repository
    line: int  # line of the opening fence
    language: str
    text: str

    @property
    def where(self) -> str:
        return f"{self.doc}:{self.line}"


@dataclass(frozen=True)
class Command:
    doc: str
    line: int
    text: str  # one logical command: comments dropped, continuations joined, spaces normalised
    source: str  # "shell", "bare", "inline"
    block: Block | None = None

    @property
    def where(self) -> str:
        return f"{self.doc}:{self.line}"

    @property
    def words(self) -> list[str]:
        return command_words(self.text)

    @property
    def program(self) -> str:
        return program_of(self.words)

    @property
    def is_template(self) -> bool:
        return is_template(self.text)

    @property
    def flags(self) -> list[str]:
        return _FLAG.findall(self.text)


def relative(path: Path) -> str:
    return str(path.relative_to(ROOT))


def fenced_blocks(path: Path) -> list[Block]:
    blocks, language, start, lines = [], None, 0, []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        fence = re.match(r"^```\s*([\w+-]*)\s*$", line)
        if language is None and fence:
            language, start, lines = fence.group(1).lower(), number, []
        elif language is not None and line.strip() == "```":
            blocks.append(Block(relative(path), start, language, "\n".join(lines) + "\n"))
            language = None
        elif language is not None:
            lines.append(line)
    assert language is None, f"{relative(path)}:{start}: unclosed code fence"
    return blocks


def strip_comment(line: str) -> str:
    """The line without a shell comment (a ``#`` outside quotes, at the start or after a space)."""
    quote = None
    for index, char in enumerate(line):
        if quote:
            if char == quote:
                quote = None
        elif char in "'\"":
            quote = char
        elif char == "#" and (index == 0 or line[index - 1].isspace()):
            return line[:index].rstrip()
    return line.rstrip()


def _normalise(text: str) -> str:
    return " ".join(text.split())


def shell_commands(block: Block) -> list[Command]:
    commands, pending, first = [], "", 0
    raw = block.text.splitlines()
    if block.language == "console":
        raw = [line[2:] if line.startswith("$ ") else "#" for line in raw]
    for offset, line in enumerate(raw, 1):
        code = strip_comment(line)
        if not pending and not code.strip():
            continue
        if not pending:
            first = block.line + offset
        if code.endswith("\\"):
            pending += code[:-1] + " "
            continue
        commands.append(Command(block.doc, first, _normalise(pending + code), "shell", block))
        pending = ""
    assert not pending, f"{block.where}: the last command ends with a backslash"
    return commands


def bare_commands(block: Block) -> list[Command]:
    commands: list[list] = []
    for offset, line in enumerate(block.text.splitlines(), 1):
        code = strip_comment(line)
        if commands and line[:1].isspace() and code.strip():
            commands[-1][1] += " " + code
        elif code.strip() and program_of(command_words(code)) != "":
            commands.append([block.line + offset, code])
        else:
            commands.append([None, ""])  # anything else (output, a tree) ends a command
    return [Command(block.doc, line, _normalise(text), "bare", block) for line, text in commands if line]


def inline_commands(path: Path) -> list[Command]:
    text = path.read_text()
    found = []
    for match in re.finditer(r"```.*?```|`([^`\n]+)`", text, flags=re.S):
        span = match.group(1)
        if not span:
            continue
        words = command_words(span)
        if words and program_of(words):
            found.append(Command(relative(path), text.count("\n", 0, match.start()) + 1, _normalise(span), "inline"))
    return found


def command_words(text: str) -> list[str]:
    try:
        return shlex.split(text)
    except ValueError:
        return text.split()


def program_of(words: list[str]) -> str:
    """The program a command runs ('' if none): past ``NAME=value`` settings, into ``NAME=$(...)``."""
    for word in words:
        if word.startswith(("$(", "(")):
            word = word.lstrip("$(")
        elif _ASSIGNMENT.match(word):
            value = word.split("=", 1)[1]
            if value.startswith("$("):
                word = value[2:]
            else:
                continue
        if word in PROGRAMS or word.startswith(".venv/bin/") or word in (".", "source"):
            return word
        return ""
    return ""


def placeholders(text: str) -> list[str]:
    return [word for word in _PLACEHOLDER.findall(text) if word not in NOT_PLACEHOLDERS]


def is_template(text: str) -> bool:
    return bool(re.search(r"\[[^\]]*\]|\|| \.\.\.", text) or placeholders(text))


def instantiate(text: str) -> str | None:
    """A template whose only template parts are ``[concrete options]``, with every option given."""
    bare = re.sub(r"\[([^\[\]]*)\]", r"\1", text)
    return None if is_template(bare) else _normalise(bare)


def subcommand(words: list[str]) -> tuple[str, ...]:
    """The words that name the program and its subcommand, e.g. ('planlab', 'plan')."""
    words = [w for w in words if not _ASSIGNMENT.match(w)]
    if not words:
        return ()
    if words[0] == "planlab":
        return tuple(words[:2])
    if words[0] in ("python", "python3", ".venv/bin/python") and len(words) > 1:
        return tuple(words[:3]) if words[1] == "-m" else tuple(words[:2])
    return tuple(words[:1])


def substitute_ports(text: str, api_port: int, workbench_port: int) -> str:
    """The one change the tests make to a documented command: the documented ports become free ones."""
    text = re.sub(r"(?<!\d)8000(?!\d)", str(api_port), text)
    return re.sub(r"(?<!\d)8080(?!\d)", str(workbench_port), text)


def uses_api(text: str) -> bool:
    return bool(re.search(r"(localhost|127\.0\.0\.1):8000\b", text))


def all_blocks() -> list[Block]:
    return [block for path in DOCUMENTS for block in fenced_blocks(path)]


def all_commands() -> list[Command]:
    commands = []
    for block in all_blocks():
        if block.language in SHELL_LANGUAGES:
            commands.extend(shell_commands(block))
        elif block.language == "":
            commands.extend(bare_commands(block))
    for path in DOCUMENTS:
        commands.extend(inline_commands(path))
    return commands
