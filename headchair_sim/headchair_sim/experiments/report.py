"""``headchair_report BAG -o DIR``: the paper-style figures and a summary.md of one experiment."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional

from .errors import ExperimentError
from .figures import FIGURES, write_figures
from .series import load_experiment
from .summary import summary_markdown


def write_report(bag: Path, out: Path) -> List[str]:
    """Write the figures and summary.md for ``bag`` into ``out``; return the files written."""
    exp = load_experiment(bag)
    figures = write_figures(exp, out)
    (out / 'summary.md').write_text(summary_markdown(exp, figures))
    return figures + ['summary.md']


def main(args: Optional[List[str]] = None) -> int:
    """Entry point of ``headchair_report``."""
    parser = argparse.ArgumentParser(
        prog='headchair_report',
        description="Figures like the paper's (" + ', '.join(FIGURES) + ') and summary.md '
                    '(duration, frames, fps, latency percentiles, time enabled, safety stops) '
                    'from a bag recorded by headchair_record.')
    parser.add_argument('bag', type=Path, help='rosbag2 folder')
    parser.add_argument('-o', '--out', type=Path, required=True, help='output folder')
    ns = parser.parse_args(args)
    try:
        files = write_report(ns.bag, ns.out)
    except ExperimentError as exc:
        print(f'headchair_report: {exc}', file=sys.stderr)
        return 2
    missing = sorted(set(FIGURES) - set(files))
    print(f'report in {ns.out}: {", ".join(files)}')
    if missing:
        print(f'headchair_report: no data for {", ".join(missing)}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
