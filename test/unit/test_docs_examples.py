"""The Python examples of the README and docs/ run as written (a stale example is a bug):
every ```python block runs; ```py marks a sketch with placeholders (not run)."""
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
