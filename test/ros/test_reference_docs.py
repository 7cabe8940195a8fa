"""The reference tables in docs/ are the declarations: docs/parameters.md lists exactly what
every node declares (default, range, read-only, meaning), docs/topics.md the topic contract,
and a running node declares exactly its table."""
import pytest

pytest.importorskip('rclpy', reason='the parameter tables import rcl_interfaces')
from srbmpc_ros.tools import reference_docs  # noqa: E402


@pytest.mark.parametrize('page', sorted(reference_docs.PAGES))
def test_committed_page_is_what_the_declarations_generate(page):
    committed = (reference_docs.DOCS / page).read_text(encoding='utf-8')
    assert committed == reference_docs.PAGES[page](), \
        f'docs/{page} is stale: python -m srbmpc_ros.tools.reference_docs --write'


def test_every_table_row_appears_in_the_parameters_page():
    text = (reference_docs.DOCS / 'parameters.md').read_text(encoding='utf-8')
    for node, (table, _) in reference_docs.NODE_TABLES.items():
        section = text.split(f'## {node}\n', 1)[1].split('\n## ', 1)[0]
        for param in table:
            assert f'| `{param.name}` |' in section, (node, param.name)
