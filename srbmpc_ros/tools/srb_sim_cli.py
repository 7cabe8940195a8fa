"""srbmpc_srb_sim --scenario FILE --out DIR: run a scenario in the single-rigid-body sim."""
import argparse
import json
import sys

from ..errors import ConfigError
from ..sim.scenario import load_scenario
from ..sim.srb_output import write_outputs
from ..sim.srb_sim import run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--scenario', required=True,
                        help='scenario YAML path or name in config/scenarios/')
    parser.add_argument('--out', required=True, help='output folder')
    parser.add_argument('--controller', choices=('mpc', 'open_loop'),
                        help='override the scenario controller')
    parser.add_argument('--formulation', choices=('vecR', 'eta'),
                        help='override the scenario formulation')
    parser.add_argument('--no-plots', action='store_true')
    args = parser.parse_args(argv)
    overrides = {k: v for k, v in (('controller', args.controller),
                                   ('formulation', args.formulation)) if v}
    try:
        scenario = load_scenario(args.scenario, **overrides)
    except ConfigError as err:
        print(f'srbmpc_srb_sim: {err}', file=sys.stderr)
        return 2
    summary = write_outputs(run(scenario), args.out, plots=not args.no_plots)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
