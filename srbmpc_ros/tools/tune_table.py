"""srbmpc_tune's results table: OUT/results.csv and OUT/results.md, one row per trial.

Columns: trial, the grid parameters (tools/tune_config.TuneConfig.label), the figures of
tools/run_metrics.COLUMNS, rtf (simulated / wall seconds while the sim stepped), wall_s
(the whole trial: build, run, close the bag, read it back) and error (why a trial did not
run to the end; empty otherwise). A figure that could not be computed is an empty cell in
the CSV and `-` in Markdown: nothing NaN is written.
"""
import csv
import math
from pathlib import Path
from typing import Dict, List, Sequence

from .run_metrics import COLUMNS

CSV_FILE = 'results.csv'
MD_FILE = 'results.md'
TAIL = (('rtf', 'simulated / wall seconds while the sim stepped'),
        ('wall_s', 'wall seconds of the whole trial'),
        ('error', 'why the trial did not run to the end'))


def format_value(value) -> str:
    """A cell: '' for None (or a non-finite number), numbers to 4 significant digits,
    booleans as yes/no, arrays as [a, b, c]."""
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.4g}' if math.isfinite(value) else ''
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(format_value(v) for v in value) + ']'
    return str(value)


def header(parameter_columns: Sequence[str]) -> List[str]:
    return ['trial', *parameter_columns, *(name for name, _ in COLUMNS),
            *(name for name, _ in TAIL)]


def write_tables(out_dir: Path, parameter_columns: Sequence[str], rows: List[Dict[str, object]],
                 preamble: Sequence[str] = ()) -> None:
    """Write both tables (rows: {column: value}; missing columns are empty)."""
    columns = header(parameter_columns)
    cells = [[format_value(row.get(c)) for c in columns] for row in rows]
    with open(out_dir / CSV_FILE, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        writer.writerows(cells)
    lines = ['# srbmpc_tune results', '', *preamble, '',
             '| ' + ' | '.join(columns) + ' |',
             '|' + '|'.join(' --- ' for _ in columns) + '|']
    for row in cells:
        lines.append('| ' + ' | '.join((c or '-').replace('|', '/') for c in row) + ' |')
    lines += ['', 'Columns (sim time, on the header stamps of the bag of each trial, '
              'OUT/trial_NN/bag):', '']
    lines += [f'- `{name}`: {meaning}' for name, meaning in (*COLUMNS, *TAIL)]
    (out_dir / MD_FILE).write_text('\n'.join(lines) + '\n', encoding='utf-8')
