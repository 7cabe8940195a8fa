"""The README and docs/ stay true: every ```python block runs as written (a stale example is
a bug; ```py marks a sketch with placeholders, not run) and every relative link names a file."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
EXAMPLES = [(page, i, block) for page in PAGES
            for i, block in enumerate(re.findall(r'```python\n(.*?)```', page.read_text(),
                                                 re.S))]


@pytest.mark.parametrize('page,index,code', EXAMPLES,
                         ids=[f'{p.name}:{i}' for p, i, _ in EXAMPLES])
def test_example_runs(page, index, code, capsys):
    exec(compile(code, f'{page.name} example {index}', 'exec'), {})


LINK = re.compile(r'\]\(([^)#\s]+)(?:#[^)]*)?\)')


@pytest.mark.parametrize('page', PAGES, ids=[p.name for p in PAGES])
def test_relative_links_point_at_files(page):
    """Every relative link and image of the README and docs/ names a file of the repository
    (a moved or renamed page is a dead link)."""
    dead = [target for target in LINK.findall(page.read_text())
            if '://' not in target and not target.startswith('mailto:')
            and not (page.parent / target).exists()]
    assert not dead, f'{page.name}: dead links {dead}'
