"""The README's and docs' generated tables are as the code's tables make them (topics,
record, modes, diagnostics keys, parameters), and the docs the README points to exist."""

from __future__ import annotations

import re

from lmpc_walking_ros.ros import doc_tables


def test_generated_tables_are_up_to_date():
    assert doc_tables.stale() == [], (
        'regenerate them: python -m lmpc_walking_ros.ros.doc_tables')


def test_every_topic_and_record_field_is_documented():
    from lmpc_walking_ros.loop.record import NAMES
    from lmpc_walking_ros.ros.interface import TOPICS

    text = (doc_tables.ROOT / 'docs' / 'interface.md').read_text()
    assert all(f'| `{t.name}` |' in text for t in TOPICS)
    assert all(f'| `{n}` |' in text for n in NAMES)


def test_the_readme_links_resolve():
    readme = (doc_tables.ROOT / 'README.md').read_text()
    links = re.findall(r'\]\((docs/[^)#]+)', readme)
    assert links and all((doc_tables.ROOT / link).is_file() for link in links)
