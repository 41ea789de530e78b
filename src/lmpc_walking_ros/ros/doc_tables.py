"""The generated parts of the README and ``docs/``: each table is written from the one table in
the code it shows (topics: ``ros/interface.py``; parameters: ``loop/settings.py``, the core's
from ``core/params.py``; the per-tick record and the loop modes: ``loop/record.py``; the
diagnostics keys: ``loop/stats.py``; the velocity planner's parameters:
``ros/velocity_planner.py``), between the markers ``<!-- generated: NAME -->`` and
``<!-- end: NAME -->``. The tests check that the files hold them as generated.

    python -m lmpc_walking_ros.ros.doc_tables           # rewrite them
    python -m lmpc_walking_ros.ros.doc_tables --check   # exit 1 if one is stale
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from pathlib import Path

from ..loop import record, settings, stats
from . import interface

ROOT = Path(__file__).resolve().parents[3]


def _diagnostics_keys() -> str:
    keys = ['lifecycle', 'solver', 'control period [ms]', 'plan', 'rebuild']  # the node's
    return ', '.join(f'`{k}`' for k in keys + stats.figure_keys()) + '\n'


def _planner_parameters() -> str:
    from .velocity_planner import SPECS, planner_defaults

    defaults = planner_defaults()
    lines = ['| name | type | default | range | meaning |', '|---|---|---|---|---|']
    for name, (_, spec) in SPECS.items():
        span = settings.range_text(spec) if spec.low is not None else '-'
        meaning = spec.description + (' (read-only)' * spec.read_only)
        lines.append(f'| `{name}` | {settings._TYPE_NAMES[spec.type]} | `{defaults[name]}` | '
                     f'{span} | {meaning} |')
    return '\n'.join(lines) + '\n'


BLOCKS: dict[str, Callable[[], str]] = {
    'topics-brief': lambda: interface.markdown_table(brief=True),
    'topics': interface.markdown_table,
    'record': record.markdown_table,
    'modes': record.modes_table,
    'diagnostics-keys': _diagnostics_keys,
    'parameters': settings.markdown_table,
    'planner-topics': lambda: interface.markdown_table(topics=interface.PLANNER_TOPICS),
    'planner-parameters': _planner_parameters,
}
# where each block lives
FILES: dict[str, tuple[str, ...]] = {
    'README.md': ('topics-brief',),
    'docs/interface.md': ('topics', 'record', 'modes', 'diagnostics-keys', 'parameters',
                          'planner-topics', 'planner-parameters'),
}


def _pattern(name: str) -> re.Pattern[str]:
    return re.compile(rf'(<!-- generated: {re.escape(name)} -->\n)(.*?)(<!-- end: '
                      rf'{re.escape(name)} -->)', re.S)


def generated(text: str, name: str) -> str | None:
    """The block ``name`` as it stands in ``text`` (None if the markers are missing)."""
    m = _pattern(name).search(text)
    return m.group(2) if m else None


def update(path: Path, names: tuple[str, ...]) -> str:
    """The text of ``path`` with its blocks regenerated (KeyError: a block's markers are
    missing)."""
    text = path.read_text()
    for name in names:
        if generated(text, name) is None:
            raise KeyError(f'{path}: no markers for the block {name!r}')
        body = BLOCKS[name]()
        text = _pattern(name).sub(lambda m, body=body: m.group(1) + body + m.group(3), text)
    return text


def stale(root: Path = ROOT) -> list[str]:
    """'file: block' of every block that is not as generated."""
    out = []
    for rel, names in FILES.items():
        text = (root / rel).read_text()
        out += [f'{rel}: {n}' for n in names if generated(text, n) != BLOCKS[n]()]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only check; exit 1 if stale')
    args = parser.parse_args(argv)
    if args.check:
        bad = stale()
        print('\n'.join(bad) if bad else 'all generated tables are up to date')
        return 1 if bad else 0
    for rel, names in FILES.items():
        (ROOT / rel).write_text(update(ROOT / rel, names))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
