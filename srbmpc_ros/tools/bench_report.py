"""srbmpc_bench_stack's output: the realtime criterion, the issue's targets and how far each
is from being met, the printed tables, and JSON without NaN (null instead)."""
import math
from typing import List, Optional

WORKING_TREE = 'working tree'

#: realtime keeps up (issue 8 item 5): under 1 % missed deadlines and latency p99 <= 3 ms;
#: and the sim kept its pace (rtf within 5 % of the factor: a sim that slips is not running
#: at the factor it was given)
MISS_LIMIT = 0.01
P99_LIMIT_MS = 3.0
PACE_TOLERANCE = 0.05

CRITERION = {'deadline_miss_fraction_below': MISS_LIMIT, 'latency_p99_ms_at_most': P99_LIMIT_MS,
             'rtf_at_least_fraction_of_factor': 1.0 - PACE_TOLERANCE}


def sustained(row: dict) -> bool:
    """Whether a realtime row meets the criterion."""
    if row.get('error'):
        return False
    miss, p99, rtf = row.get('deadline_miss_fraction'), row.get('latency_p99_ms'), row.get('rtf')
    if miss is None or p99 is None or rtf is None or any(
            isinstance(v, float) and math.isnan(v) for v in (miss, p99, rtf)):
        return False
    return (miss < MISS_LIMIT and p99 <= P99_LIMIT_MS
            and rtf >= (1.0 - PACE_TOLERANCE) * row['real_time_factor'])


def clean(value):
    """NaN and infinities -> None, recursively (nothing NaN is written)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean(v) for v in value]
    return value


def default_row(rows: List[dict], setup: str, mode: str = 'lockstep',
                design: str = WORKING_TREE) -> Optional[dict]:
    """The first row of (design, setup, mode): the default configuration."""
    for row in rows:
        if (row.get('design'), row['setup'], row['mode']) == (design, setup, mode):
            return row
    return None


def _rtf(row: Optional[dict]) -> Optional[float]:
    if row is None or row.get('error') or row.get('rtf') is None:
        return None
    return float(row['rtf'])


def _ratio_target(name: str, numerator, denominator, required: float) -> dict:
    a, b = _rtf(numerator), _rtf(denominator)
    target = {'target': name, 'required': f'required >= {required:g}'}
    if a is None or b is None or b <= 0.0:
        missing = 'baseline (--baseline PATH)' if denominator is None else 'a row failed'
        return {**target, 'value': None, 'met': None, 'note': f'not measured: {missing}'}
    ratio = a / b
    met = ratio >= required
    note = 'met' if met else (f'missed by {100.0 * (1.0 - ratio / required):.0f} % '
                              f'(needs {required / ratio:.2f}x more)')
    return {**target, 'value': ratio, 'met': met, 'note': note}


def _cpu_ratio(name: str, numerator, denominator) -> Optional[dict]:
    """Information beside a target: the same ratio in sim seconds per CPU second (what the
    ratio would be had both runs had the same share of the shared machine's CPUs)."""
    values = [None if r is None else r.get('sim_s_per_cpu_s') for r in (numerator, denominator)]
    if None in values or not values[1]:
        return None
    return {'target': name, 'required': 'information', 'value': values[0] / values[1],
            'met': None, 'note': f'CPU share {numerator["cpu_share"]:.2f} vs '
            f'{denominator["cpu_share"]:.2f}'}


def targets(rows: List[dict], baseline: Optional[str], realtime: dict) -> List[dict]:
    """The issue's targets from the default rows (baseline: its design label or None), each
    followed by the same ratio on CPU time where both rows have it (information)."""
    one = default_row(rows, 'one_process')
    sep = default_row(rows, 'separate_processes')
    core = default_row(rows, 'core_only')
    base_one = default_row(rows, 'one_process', design=baseline) if baseline else None
    base_sep = default_row(rows, 'separate_processes', design=baseline) if baseline else None
    out = [
        _ratio_target('one_process lockstep rtf / baseline one_process lockstep rtf', one,
                      base_one, 5.0),
        _cpu_ratio('  the same in sim s per CPU s', one, base_one),
        _ratio_target('separate_processes lockstep rtf / baseline separate_processes '
                      'lockstep rtf', sep, base_sep, 4.0),
        _cpu_ratio('  the same in sim s per CPU s', sep, base_sep),
        _ratio_target('one_process lockstep rtf / core_only rtf', one, core, 0.5),
        _cpu_ratio('  the same in sim s per CPU s', one, core),
    ]
    out = [t for t in out if t is not None]
    core_rtf = _rtf(core)
    for setup in ('one_process', 'separate_processes'):
        found = realtime.get(setup)
        if found is None:
            continue
        factor = found.get('sustained_factor')
        value = {'target': f'{setup} realtime: highest sustained real_time_factor',
                 'required': 'reported: < 1 % misses, p99 <= 3 ms, the sim at pace',
                 'value': factor, 'met': None,
                 'note': 'none of the factors tried was sustained' if factor is None
                 else 'reported'}
        out.append(value)
        if setup == 'one_process':
            applies = core_rtf is not None and core_rtf >= 2.0
            met = bool(factor is not None and factor >= 1.0) if applies else None
            note = ('met' if met else f'missed: sustained {factor} < 1.0') if applies else \
                (f'does not apply here: core_only rtf {core_rtf:.3f} < 2' if core_rtf
                 is not None else 'core_only not measured')
            out.append({'target': 'one_process realtime sustained at 1.0 where core_only '
                        'rtf >= 2', 'required': 'required 1.0', 'value': factor,
                        'met': met, 'note': note})
    return out


def _f(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    return format(value, fmt)


def row_line(row: dict) -> str:
    what = row.get('variant', 'default')
    if row['mode'] == 'realtime':
        what = f"factor {row['real_time_factor']:g}" + ('' if 'variant' in row else ' (default)')
    head = f"{row.get('design', ''):<16} {row['setup']:<18} {row['mode']:<8} {what:<26}"
    if row.get('error'):
        lines = row['error'].strip().splitlines()
        return f'{head} ERROR: {lines[0][:80]} ... {lines[-1][-160:]}'
    miss = row.get('deadline_miss_fraction')
    extra = ''
    if row['mode'] == 'realtime':
        extra = '  sustained' if row.get('sustained') else '  not sustained'
    if row.get('fell'):
        extra += '  FELL'
    return (f"{head} rtf {_f(row.get('rtf'), '6.3f')}  latency median "
            f"{_f(row.get('latency_median_ms'), '6.2f')} ms p99 "
            f"{_f(row.get('latency_p99_ms'), '7.2f')} ms  missed "
            f"{_f(None if miss is None else 100.0 * miss, '5.1f')} %{extra}")


def floor_line(row: dict) -> str:
    """One line of the rclpy floor (tools/bench_floor) at a realtime factor's sample rate."""
    head = (f"{'rclpy floor':<16} {'empty answer':<18} {'realtime':<8} "
            f"{'factor ' + format(row['real_time_factor'], 'g'):<26}")
    if row.get('error'):
        return f"{head} ERROR: {row['error'][:160]}"
    return (f"{head} {row['rate_hz']:g} Hz    latency median "
            f"{_f(row.get('latency_median_ms'), '6.2f')} ms p99 "
            f"{_f(row.get('latency_p99_ms'), '7.2f')} ms  missed "
            f"{_f(100.0 * row['deadline_miss_fraction'], '5.1f')} %")


def print_report(report: dict) -> None:
    print('\nresults (rtf = sim s / wall s from the first physics step; latency: a '
          'joint_states sample -> its joint_commands)')
    for row in report['results']:
        print('  ' + row_line(row))
    for row in report.get('floor', []):
        print('  ' + floor_line(row))
    load = [round(v, 2) for v in report['load_average']]
    load_end = [round(v, 2) for v in report['load_average_end']]
    print(f"\ntargets (load average {load}, calibration {report['calibration_s']:.2f} s CPU; "
          f"at the end {load_end}, {report['calibration_end_s']:.2f} s)")
    for t in report['targets']:
        value = t['value']
        shown = '-' if value is None else (f'{value:.3g}' if isinstance(value, float)
                                           else str(value))
        verdict = {True: 'MET', False: 'MISSED', None: ''}[t['met']]
        print(f"  {t['target']:<76} {shown:>7}  ({t['required']}) {verdict:<6} {t['note']}")
    for skipped in report['skipped']:
        print(f"  skipped: {skipped['what']}: {skipped['reason']}")
