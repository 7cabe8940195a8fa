"""srbmpc_plot: PNGs of a run, from a bag of the node stack or a single-rigid-body CSV.

    srbmpc_plot BAG --out DIR

BAG: a rosbag2 folder (srbmpc_record, ros2 bag record), its .mcap, or a `trajectory.csv` of
`srbmpc_srb_sim` (or the folder holding it). Both go through tools/run_data.RunData and the
same figures (tools/run_plots). Figures whose inputs are missing are skipped with a one-line
note, printed and written to DIR/notes.txt. Exit 0 when at least one figure was written, 1
(with the reason) when the input cannot be read or nothing could be drawn.
"""
import argparse
import sys
from pathlib import Path

from ..errors import ConfigError

NOTES_FILE = 'notes.txt'


def load_run(path):
    """RunData of a bag folder, a .mcap, a trajectory.csv or a folder holding one."""
    from .run_data import load_srb_csv
    path = Path(path)
    if path.suffix == '.csv':
        return load_srb_csv(path)
    if path.is_dir() and not (path / 'metadata.yaml').exists() and \
            (path / 'trajectory.csv').is_file():
        return load_srb_csv(path / 'trajectory.csv')
    from .bag_data import load_bag
    return load_bag(path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='srbmpc_plot', description=__doc__.splitlines()[0])
    parser.add_argument('bag', help='rosbag2 folder, .mcap, or trajectory.csv')
    parser.add_argument('--out', required=True, help='folder for the PNGs and notes.txt')
    args = parser.parse_args(argv)
    try:
        data = load_run(args.bag)
    except ConfigError as err:
        print(f'srbmpc_plot: {err}', file=sys.stderr)
        return 1
    from .run_plots import write_figures
    report = write_figures(data, args.out)
    out = Path(args.out)
    (out / NOTES_FILE).write_text(''.join(f'{note}\n' for note in report.notes),
                                  encoding='utf-8')
    for path in report.written:
        print(f'wrote {path}')
    for note in report.notes:
        print(f'note: {note}')
    if not report.written:
        print(f'srbmpc_plot: nothing could be drawn from {args.bag}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
