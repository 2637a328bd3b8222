"""What ``python train.py --help`` says, read from the config files' own comments: each group a command line
chooses from (the comment beside it in ``conf/config.yaml``'s defaults list) with its options, each
top-level key with its value and its comment, the installed commands and the flags that show more.
``python train.py --help GROUP`` lists a group's options, each with the first sentence of its file's
comment. Nothing here imports the run's modules (torch and the rest): ``--help`` stays quick.
"""

from __future__ import annotations

import re
import shutil
import textwrap
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from importlib.resources import files
from typing import Any

from omegaconf import DictConfig, OmegaConf

from .config import group_folders, group_options

DOCS = "docs/ (an MkDocs site: `mkdocs serve`); the config groups and keys: docs/configuration.md"

# The flags that show more than --help does, and what each shows.
MORE = {
    "python train.py --help GROUP": "each option of GROUP, described",
    "python train.py ... --cfg job": "the full config this command composes (--resolve: values resolved)",
    "python train.py ... --info": "where each config comes from: the search path, the defaults tree",
    "python train.py --hydra-help": "Hydra's own flags (-m, --cfg, --info, --run, ...)",
}

# The installed commands besides this one (pyproject.toml's [project.scripts]) and what each does.
COMMANDS = {
    "qe-report DIR...": "figures and a summary.md of runs (--by KEY: one per value of KEY)",
    "qe-render RUN_DIR": "a GIF of a run's centre policy (the PyBullet robots, env=gym)",
}

_DEFAULT = re.compile(
    r"^\s*-\s+(?P<group>[\w/]+)(?:@(?P<at>[\w.]+))?:\s*(?P<option>\S+)\s*(?:#\s*(?P<text>.*))?$"
)
_MORE = re.compile(
    r"^\s*#\s+(?P<plus>\+?)(?P<group>[\w/]+)(?:@(?P<at>[\w.]+))?=(?P<name>[A-Z]+)\s+#\s*(?P<text>.+)$"
)
_KEY = re.compile(r"^(?P<indent> *)(?P<key>[A-Za-z_]\w*):(?P<value>[^#]*?)\s*(?:#\s*(?P<text>.*))?$")


@dataclass(frozen=True)
class Group:
    """A config group as a command line chooses it.

    Args:
        name: Its folder under ``conf/`` (``objective/ranker``).
        text: What it chooses (the config's comment).
        at: The package it is chosen at (``env.archive``), or "" for the group's own key.
        plus: Whether choosing it adds to the config (``+experiment=``).
    """

    name: str
    text: str
    at: str = ""
    plus: bool = False

    @property
    def override(self) -> str:
        """The left side of the override that chooses it (``archive@env.archive``)."""
        return f"{'+' if self.plus else ''}{self.name}{'@' + self.at if self.at else ''}"


@dataclass(frozen=True)
class Key:
    """A top-level key of ``conf/config.yaml``.

    Args:
        name: The key.
        value: Its value as written ("" for a mapping).
        text: Its comment.
        children: A mapping's keys and their values, as written (``_target_`` left out).
    """

    name: str
    value: str
    text: str
    children: tuple[tuple[str, str], ...] = ()


@cache
def primary_text() -> str:
    """``conf/config.yaml``, comments included.

    Returns:
        The file's text.
    """
    return files("qe.conf").joinpath("config.yaml").read_text()


@cache
def config_groups() -> tuple[Group, ...]:
    """The groups a command line chooses from, as ``conf/config.yaml`` describes them: its defaults list's,
    then the ones its comment below that list names (``+experiment=NAME  # ...``).

    Returns:
        The groups, the defaults list's first.
    """
    found, more, inside = [], [], False
    for line in primary_text().splitlines():
        if line.startswith("defaults:"):
            inside = True
            continue
        if inside and line and not line[0].isspace():
            break
        if not inside:
            continue
        if (entry := _DEFAULT.match(line)) and entry["group"] != "_self_":
            found.append(Group(entry["group"], (entry["text"] or "").strip(), entry["at"] or ""))
        elif entry := _MORE.match(line):
            more.append(Group(entry["group"], entry["text"].strip(), entry["at"] or "", bool(entry["plus"])))
    return (*found, *more)


@cache
def top_level_keys() -> tuple[Key, ...]:
    """The top-level keys of ``conf/config.yaml`` but its defaults list and ``hydra``, with their comments.

    Returns:
        The keys, in the file's order, each with its children (one level).
    """
    keys: list[Key] = []
    skipping = False
    for line in primary_text().splitlines():
        found = _KEY.match(line)
        if found is None:
            continue
        if not found["indent"]:
            skipping = found["key"] in ("defaults", "hydra")
            if not skipping:
                keys.append(Key(found["key"], found["value"].strip(), (found["text"] or "").strip()))
        elif not skipping and keys and not found["key"].startswith("_") and len(found["indent"]) == 2:
            last = keys[-1]
            child = (found["key"], found["value"].strip())
            keys[-1] = Key(last.name, last.value, last.text, (*last.children, child))
    return tuple(keys)


def option_texts(group: str, searchpath: Iterable[str] = ()) -> dict[str, str]:
    """Each option of ``group`` (``conf/<group>/``, then each ``hydra.searchpath`` entry's) and the first
    sentence of the comment its file opens with.

    Args:
        group: The group's name (``env``, ``objective``).
        searchpath: The ``hydra.searchpath`` entries (``file://``, ``pkg://``).

    Returns:
        {option: its first sentence, "" where its file opens with no comment}.
    """
    folders = group_folders(group, searchpath)
    texts = {}
    for name in group_options(group, searchpath):
        found = [f.joinpath(f"{name}.yaml") for f in folders if f.joinpath(f"{name}.yaml").is_file()]
        texts[name] = first_sentence(found[0].read_text()) if found else ""  # the first on the path wins
    return texts


def first_sentence(yaml_text: str) -> str:
    """The first sentence of the comment a YAML file opens with: its prose, up to a command it shows
    (a line indented past ``# ``), ``# @package`` lines left out.

    Args:
        yaml_text: The file's text.

    Returns:
        The sentence, without a trailing ", with", ", as follows" or ":"; "" where there is no comment.
    """
    lines = []
    for line in yaml_text.splitlines():
        if not line.startswith("#") or line.startswith("#  "):
            break
        if not line.startswith("# @package"):
            lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    found = re.match(r"(.+?[.!?])(?=\s+[A-Z(`]|\s*$)", text)
    sentence = found.group(1) if found else text
    return re.sub(r"(,? with|,? as follows|:)$", "", sentence.strip())


def shown(value: Any) -> str:
    """A value as a command line writes it (``true``, ``null``).

    Args:
        value: A config value.

    Returns:
        Its text.
    """
    if isinstance(value, bool):
        return str(value).lower()
    return "null" if value is None else str(value)


def value_of(root: DictConfig | None, key: str, written: str) -> str:
    """The value ``key`` has in this command's config (its overrides and choices applied), else as written.

    Args:
        root: This command's composed config; None where there is none.
        key: A dotted key.
        written: The value as ``conf/config.yaml`` writes it.

    Returns:
        The value's text.
    """
    if root is not None:
        try:
            value = OmegaConf.select(root, key, throw_on_missing=False)
        except Exception:  # noqa: BLE001 (an interpolation this command cannot resolve: show it as written)
            value = None
        if value is not None:
            return shown(value)
    return written


def width() -> int:
    """The terminal's width, between 80 and 120 columns (100 where there is no terminal).

    Returns:
        The number of columns.
    """
    return min(120, max(80, shutil.get_terminal_size((100, 24)).columns))


def entry(left: str, text: str, column: int, cols: int) -> list[str]:
    """One entry of a list, indented by two.

    Args:
        left: What the entry names (``seed=0``).
        text: Its description, from ``column`` on and wrapped below it there; after a ``left`` wider
            than the column on the same line if both fit, else on the next.
        column: Where descriptions start.
        cols: The width to wrap at.

    Returns:
        The entry's lines.
    """
    head = f"  {left}"
    wrap = dict(width=cols, subsequent_indent=" " * column, break_long_words=False, break_on_hyphens=False)
    if len(head) < column - 1:
        return textwrap.wrap(text, initial_indent=head.ljust(column), **wrap) or [head]
    if len(head) + 2 + len(text) <= cols:
        return [f"{head}  {text}".rstrip()]
    return [head, *textwrap.wrap(text, initial_indent=" " * column, **wrap)]


def help_text(root: DictConfig | None = None) -> str:
    """What ``--help`` prints for the config ``root`` (a command's, ``hydra`` node included), or for the
    defaults where it is None.

    Args:
        root: The composed config Hydra prints help for; its overrides and choices are shown.

    Returns:
        The text; a ``$`` in it is doubled, as Hydra's ``string.Template`` reads it back.
    """
    hydra = root.hydra if root is not None and "hydra" in root else None
    choices = dict(hydra.runtime.choices) if hydra is not None else {}
    searchpath = list(hydra.searchpath) if hydra is not None else []
    header = str(hydra.help.header) if hydra is not None else "QE-ES"
    cols = width()
    out = [header]
    out += [
        "Usage: python train.py [GROUP=OPTION ...] [KEY=VALUE ...]     one run (installed as qe-train)",
        "       python train.py -m KEY=A,B ... [+experiment=NAME]      a sweep: one run per combination",
        "",
        "Groups (GROUP=OPTION; [this command's choice]):",
    ]
    for group in config_groups():
        chosen = choices.get(group.override.lstrip("+"), choices.get(group.name))
        options = " ".join(f"[{o}]" if o == chosen else o for o in group_options(group.name, searchpath))
        left = f"{group.override}=NAME" if group.at or group.plus else group.name
        out += entry(left, f"{group.text}: {options}", 14, cols)
    out += ["", "Keys (KEY=VALUE; this command's value):"]
    for key in top_level_keys():
        if key.children:
            left = " ".join(f"{key.name}.{c}={value_of(root, f'{key.name}.{c}', v)}" for c, v in key.children)
        else:
            left = f"{key.name}={value_of(root, key.name, key.value)}"
        out += entry(left, key.text, 24, cols)
    out += ["", "Also installed (each takes --help):"]
    out += [line for name, text in COMMANDS.items() for line in entry(name, text, 33, cols)]
    out += ["More:"]
    out += [line for flags, text in MORE.items() for line in entry(flags, text, 33, cols)]
    out += [f"Docs: {DOCS}"]
    return "\n".join(out).replace("$", "$$")


def group_help(group: str, searchpath: Iterable[str] = ()) -> str:
    """What ``python train.py --help GROUP`` prints: each option of ``group`` with its description.

    Args:
        group: A folder under ``conf/`` (``env``, ``objective/ranker``).
        searchpath: ``hydra.searchpath`` entries whose ``<dir>/<group>/`` hold options of one's own.

    Returns:
        The text.

    Raises:
        ValueError: ``group`` has no options: one line naming the groups there are.
    """
    texts = option_texts(group, searchpath)
    described = {g.name: g for g in config_groups()}
    if not texts:
        raise ValueError(f"--help {group}: no such config group; choose one of {sorted(described)}")
    about = described.get(group)
    override = f"{about.override}=NAME" if about is not None and (about.at or about.plus) else f"{group}=NAME"
    title = f"{override}: {about.text}" if about is not None else override
    cols = width()
    column = max(len(n) for n in texts) + 5
    lines = [title, ""]
    lines += [line for name, text in texts.items() for line in entry(name, text, column, cols)]
    return "\n".join(lines)
