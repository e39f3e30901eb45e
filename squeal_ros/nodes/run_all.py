"""``squeal-run``: squeal nodes in one process, for small computers.

Without ``--site`` it starts the predictor, the detector, the lubricator
simulator and (with ``--with-curvature``, for onboard use) the curvature
estimator on one single-threaded executor (``--threads N``, N >= 2: a
multi-threaded one; see :func:`~squeal_ros.nodes.runner.run_nodes` for why
it is not the default). ``--ros-args`` apply to every node (remaps such as
``-r mic/audio:=my/mic``, ``-r __ns:=/site1``, and ``--params-file`` with one
section per node name). ``--no-lubricator`` leaves the simulator out when a
real controller is present.

``--site FILE`` starts the nodes a site file lists instead, each with its
own name, remaps and parameters (``config/nodes/two_mic_site.yaml``: two
microphones, two detectors, one predictor, one lubricator)::

    nodes:
      mic1_detector:              # node name
        kind: detector            # predictor | detector | lubricator_sim | curvature_estimator
        remap: {mic/audio: mic1/audio}   # FROM: TO, relative names stay in the namespace
        parameters: {mounting: wayside}

Usage::

    squeal-run [--site FILE] [--no-lubricator] [--with-curvature] [--threads N] [--ros-args ...]
"""
from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from squeal_ros.nodes.runner import StartError, run_nodes, wants_help
from squeal_ros.validation import ParameterError, check_keys

__all__ = ['KINDS', 'build_parser', 'load_site', 'main']

#: Node kinds of a site file: module and class.
KINDS = {
    'predictor': ('squeal_ros.nodes.predictor_node', 'PredictorNode'),
    'detector': ('squeal_ros.nodes.detector_node', 'DetectorNode'),
    'lubricator_sim': ('squeal_ros.nodes.lubricator_sim_node', 'LubricatorSimNode'),
    'curvature_estimator': ('squeal_ros.nodes.curvature_estimator_node', 'CurvatureEstimatorNode'),
}


def _node_class(kind: str) -> Any:
    import importlib
    module, name = KINDS[kind]
    return getattr(importlib.import_module(module), name)


def build_parser() -> argparse.ArgumentParser:
    from squeal_ros.nodes.base import node_help
    sections = [node_help(_node_class(kind)).split('\n', 2)[2].rstrip() for kind in KINDS]
    p = argparse.ArgumentParser(
        prog='squeal-run', description='Squeal nodes in one process.', formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='ROS arguments go after --ros-args (e.g. --ros-args -r __ns:=/site1 --params-file FILE) and apply '
        'to every node.\n\nThe nodes:\n\n' + '\n\n'.join(sections))
    p.add_argument('--site', metavar='FILE', help='site file: the nodes to start, with names, remaps, parameters')
    p.add_argument('--no-lubricator', action='store_true', help='do not start the lubricator simulator')
    p.add_argument('--with-curvature', action='store_true', help='also start the curvature estimator (onboard)')
    p.add_argument('--threads', type=int, default=None, help='executor threads (default 1; N >= 2: MultiThreadedExecutor)')
    return p


def load_site(path: str | Path) -> list[Callable[[], Any]]:
    """The node factories of a site file (see the module docstring).

    Raises:
        ParameterError: unreadable file, unknown key or kind, bad remap or parameter value types.
    """
    import yaml
    from rclpy.parameter import Parameter

    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ParameterError('--site', str(path), 'a readable site file', exc.strerror or str(exc)) from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ParameterError('--site', str(path), 'a YAML site file', str(exc).splitlines()[0]) from None
    check_keys('site', data, ('nodes',))
    nodes = data['nodes']
    if not isinstance(nodes, Mapping) or not nodes:
        raise ParameterError('site.nodes', nodes, 'a mapping of node name to {kind, remap, parameters}')
    factories: list[Callable[[], Any]] = []
    for name, spec in nodes.items():
        field = f'site.nodes.{name}'
        check_keys(field, spec, ('kind',), ('remap', 'parameters'))
        if spec['kind'] not in KINDS:
            raise ParameterError(f'{field}.kind', spec['kind'], 'one of ' + ', '.join(KINDS))
        remap = spec.get('remap') or {}
        params = spec.get('parameters') or {}
        for what, table in (('remap', remap), ('parameters', params)):
            if not isinstance(table, Mapping):
                raise ParameterError(f'{field}.{what}', table, 'a mapping')
        cli = ['--ros-args', '-r', f'__node:={name}']
        for src, dst in remap.items():
            if not isinstance(src, str) or not isinstance(dst, str):
                raise ParameterError(f'{field}.remap.{src}', dst, 'a topic name')
            cli += ['-r', f'{src}:={dst}']
        try:
            overrides = [Parameter(str(k), value=v) for k, v in params.items()]
        except TypeError as exc:
            raise ParameterError(f'{field}.parameters', params, 'bool, int, float or string values', str(exc)) from None
        factories.append(functools.partial(_node_class(spec['kind']), cli_args=cli, parameter_overrides=overrides))
    return factories


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    ros = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros = argv[:i], argv[i:]
    if wants_help(argv):
        build_parser().print_help()
        return 0
    opts = build_parser().parse_args(argv)
    if opts.site:
        try:
            factories = load_site(opts.site)
        except (ParameterError, StartError) as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
    else:
        factories = [_node_class('predictor'), _node_class('detector')]
        if not opts.no_lubricator:
            factories.append(_node_class('lubricator_sim'))
        if opts.with_curvature:
            factories.append(_node_class('curvature_estimator'))
    return run_nodes(factories, ['squeal-run'] + ros, threads=opts.threads)


if __name__ == '__main__':
    raise SystemExit(main())
