"""``lmpc-walking-bench``: the solver benchmark (``solvers.py``) and, by flag, the other
ROS-free benchmarks of the core: the window construction (``--window``, ``window.py``), a new
plan's cost (``--intake``, ``intake.py``), the settling time (``--settle``, ``settle.py``),
the capture-weight sweep (``--capture-sweep``, ``capture_sweep.py``), the push benchmark
(``--pushes``, ``pushes.py``) and the walk through an estimator's noise (``--noise``,
``noise.py``).

    lmpc-walking-bench [--quick] [--cpu-time] [--set NAME=VALUE ...] [--json PATH] [--out DIR]
    lmpc-walking-bench --settle [--set NAME=VALUE ...] [--json PATH]
    lmpc-walking-bench --capture-sweep 0,3,10,30,100 [--json PATH]
    lmpc-walking-bench --window [--json PATH]
    lmpc-walking-bench --intake [--json PATH]
    lmpc-walking-bench --pushes [...]      the push benchmark (lmpc-walking-bench --pushes -h)
    lmpc-walking-bench --noise [...]       noise on the state (lmpc-walking-bench --noise -h)
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

from . import capture_sweep, intake, settle, solvers, window
from .pushes import parse_overrides


def _write_json(path: Path | None, data: object) -> None:
    if path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if '--pushes' in argv:
        from . import pushes

        return pushes.main([a for a in argv if a != '--pushes'])
    if '--noise' in argv:
        from . import noise

        return noise.main([a for a in argv if a != '--noise'])
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--pushes', action='store_true',
                        help='the push benchmark instead (see lmpc-walking-bench --pushes -h)')
    parser.add_argument('--quick', action='store_true', help='a reduced walk (< 1 min)')
    parser.add_argument('--json', type=Path, default=None, help='write the summary here')
    parser.add_argument('--out', type=Path, default=Path('out/bench'),
                        help='directory for the table and the plots')
    parser.add_argument('--window', action='store_true',
                        help='only the window construction on the shipped configuration')
    parser.add_argument('--intake', action='store_true',
                        help='only the cost of a new plan, by plan length')
    parser.add_argument('--settle', action='store_true',
                        help='only the settling time of the demo walk after its last touchdown')
    parser.add_argument('--set', action='append', metavar='NAME=VALUE',
                        help='a core parameter other than the shipped one (repeatable), e.g. '
                        'capture_weight=0')
    parser.add_argument('--cpu-time', action='store_true',
                        help="solve times as the thread CPU time of the backends' calls "
                        '(a shared machine), not their wall-clock figures')
    parser.add_argument('--capture-sweep', default=None, metavar='W,W,...',
                        help='only the figures behind the choice of capture_weight, per weight')
    args = parser.parse_args(argv)

    if args.capture_sweep:
        print(capture_sweep.HEADER, flush=True)
        _write_json(args.json, capture_sweep.figures(
            tuple(float(w) for w in args.capture_sweep.split(','))))
        return 0
    overrides = parse_overrides(args.set)
    if args.settle:
        figures = settle.settle_figures(overrides)
        where = ''.join(f', {k} = {v}' for k, v in overrides)
        for name, f in figures.items():
            print(f'{name}{where}: at rest {f["settle_s"]:.2f} s after the last touchdown '
                  f'(CoM within 2 cm of the final reference, slower than 1 cm/s); worst ZMP '
                  f'margin {f["worst_zmp_margin_mm"]:.3f} mm')
        _write_json(args.json, figures)
        return 0
    if args.window or args.intake:
        summary: dict = {}
        if args.window:
            summary['window'] = window.window_figures(args.quick)
            print(window.table(summary['window']), end='')
        if args.intake:
            lengths = (15, 35, 500) if args.quick else (15, 35, 500, 5000)
            summary['intake'] = intake.intake_figures(lengths)
            print(intake.table(summary['intake']), end='')
            summary['loop_intake'] = intake.loop_intake_figures(lengths)
            print("\nThrough the walking loop (the node's path), thread CPU time:\n")
            print(intake.loop_table(summary['loop_intake']), end='')
        _write_json(args.json, summary)
        return 0
    return _solvers(args, overrides)


def _solvers(args: argparse.Namespace, overrides: tuple) -> int:
    started = time.perf_counter()
    runs = [solvers.run(scheme, scenario, args.quick, overrides, args.cpu_time)
            for scheme in ('constant', 'variable') for scenario in ('nominal', 'push')]
    rows = [solvers.summarise(r, name, rec) for r in runs for name, rec in r.records.items()]
    rows += [solvers.summarise(r, f'{solvers.ORACLE} (oracle)', r.oracle) for r in runs]
    args.out.mkdir(parents=True, exist_ok=True)
    solvers.write_windows(runs, args.out / 'windows.csv')
    figures = solvers.plots(runs, args.out)
    header = (f'lmpc-walking-bench{" --quick" * args.quick}'
              + ''.join(f' --set {k}={v}' for k, v in overrides) + ' --cpu-time' * args.cpu_time
              + f': {platform.machine()}, Python '
              f'{platform.python_version()}, {time.perf_counter() - started:.0f} s; solve '
              "times are the backends' own calls"
              + (' (thread CPU time)' if args.cpu_time else '')
              + ', interleaved in one process.\n\n')
    lam = max(r.max_multiplier for r in runs)
    text = (header + solvers.markdown(rows) + '\nTargets:\n\n' + solvers.targets(rows)
            + f'- largest multiplier at the optimum (quadprog): {lam:.0f}\n')
    (args.out / 'bench.md').write_text(text)
    print(text, end='')
    print('plots: ' + ', '.join(str(p) for p in figures) + f'; per window: {args.out}/windows.csv')
    _write_json(args.json, rows)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
