"""``squeal-run``: every squeal node in one process, for small computers.

Starts the predictor, the detector, the lubricator simulator and (with
``--with-curvature``, for onboard use) the curvature estimator in one
process on one single-threaded executor (``--threads N``, N >= 2: a
multi-threaded one; see :func:`~squeal_ros.nodes.runner.run_nodes` for why
it is not the default). ``--ros-args``
apply to every node (remaps such as ``-r /mic/audio:=/my/mic``, and
``--params-file`` with one section per node name). ``--no-lubricator``
leaves the simulator out when a real controller is present.

Usage::

    squeal-run [--no-lubricator] [--with-curvature] [--threads N] [--ros-args ...]
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from squeal_ros.nodes.runner import run_nodes

__all__ = ['build_parser', 'main']


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='squeal-run',
                                description='Every squeal node in one process.')
    p.add_argument('--no-lubricator', action='store_true', help='do not start the lubricator simulator')
    p.add_argument('--with-curvature', action='store_true', help='also start the curvature estimator (onboard)')
    p.add_argument('--threads', type=int, default=None, help='executor threads (default 1; N >= 2: MultiThreadedExecutor)')
    return p


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ros = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros = argv[:i], argv[i:]
    opts = build_parser().parse_args(argv)
    from squeal_ros.nodes.detector_node import DetectorNode
    from squeal_ros.nodes.predictor_node import PredictorNode
    factories = [PredictorNode, DetectorNode]
    if not opts.no_lubricator:
        from squeal_ros.nodes.lubricator_sim_node import LubricatorSimNode
        factories.append(LubricatorSimNode)
    if opts.with_curvature:
        from squeal_ros.nodes.curvature_estimator_node import CurvatureEstimatorNode
        factories.append(CurvatureEstimatorNode)
    return run_nodes(factories, ['squeal-run'] + ros, threads=opts.threads)


if __name__ == '__main__':
    raise SystemExit(main())
