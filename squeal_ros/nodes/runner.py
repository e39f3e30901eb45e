"""Process entry point shared by the node modules.

Starts rclpy, builds the nodes, reports what they did not understand, logs
one INFO line per node when it is ready, spins until SIGINT or SIGTERM
(rclpy's signal handlers, installed by :func:`rclpy.init`, shut the context
down on both; :class:`~rclpy.executors.ExternalShutdownException` ends the
spin), and tears everything down.

Errors a user makes end the process with exit code 2 and one line on stderr,
no traceback: a bad start-up parameter (naming the parameter, the value and
the allowed range), a ``--params-file`` that is missing or not a ros2
params file, bad ``--ros-args``.

Start-up warnings:

- an override (``-p`` or a params-file key that applies to the node) that
  names no parameter declared by this node or, in ``squeal-run``, by
  another node of the process, with the nearest declared name;
- a params-file section that applies to no node of the process. A section
  applies to a node when its key is the node's fully qualified name
  (``/site1/mic2_detector``; a key without a leading ``/`` counts from the
  root, so ``detector:`` is ``/detector``), or a wildcard pattern of it:
  ``*`` one name token, ``/**`` any number of namespace tokens
  (``/**:`` every node, ``/**/detector:`` a node named detector in any
  namespace). After ``-r __node:=mic2_detector`` a ``detector:`` section no
  longer applies; after ``-r __ns:=/site1`` it needs ``/site1/detector:``
  or ``/**/detector:``.
"""
from __future__ import annotations

import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from squeal_ros.nodes.params import unknown_overrides
from squeal_ros.validation import ParameterError

__all__ = ['StartError', 'params_files', 'run_nodes', 'section_matches', 'spin_node', 'wants_help']


class StartError(Exception):
    """A start-up problem the user has to fix (one line, exit code 2)."""


def _ros_args(args: Sequence[str]) -> list[str]:
    """The arguments after the first ``--ros-args`` (up to a ``--``)."""
    args = list(args)
    if '--ros-args' not in args:
        return []
    rest = args[args.index('--ros-args') + 1:]
    return rest[:rest.index('--')] if '--' in rest else rest


def wants_help(args: Sequence[str]) -> bool:
    """``-h`` or ``--help`` before any ``--ros-args``."""
    args = list(args)
    head = args[:args.index('--ros-args')] if '--ros-args' in args else args
    return '-h' in head or '--help' in head


def params_files(args: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The ``--params-file`` files of ``--ros-args``, checked: {path: {section key: parameters}}.

    Raises:
        StartError: a file is missing, unreadable, not YAML, or not in the ros2 params-file form
            (``node_name: {ros__parameters: {name: value}}``).
    """
    import yaml

    ros = _ros_args(args)
    out: dict[str, dict[str, Any]] = {}
    for i, a in enumerate(ros):
        if a != '--params-file':
            continue
        if i + 1 >= len(ros):
            raise StartError('--params-file needs a file name')
        path = ros[i + 1]
        try:
            data = yaml.safe_load(Path(path).read_text())
        except OSError as exc:
            raise StartError(f'--params-file {path}: cannot read it ({exc.strerror or exc})') from None
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise StartError(f'--params-file {path}: not valid YAML ({why})') from None
        if not isinstance(data, dict) or not data:
            raise StartError(f'--params-file {path}: not a ros2 params file (expected '
                             "'<node name>: {ros__parameters: {...}}' sections)")
        sections: dict[str, Any] = {}
        for key, section in data.items():
            if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
                raise StartError(f"--params-file {path}: section '{key}' has no 'ros__parameters' mapping")
            sections[str(key)] = section['ros__parameters']
        out[path] = sections
    return out


def section_matches(key: str, fully_qualified_name: str) -> bool:
    """Whether params-file section ``key`` applies to the node ``fully_qualified_name`` (see module doc)."""
    key = key if key.startswith('/') else '/' + key
    pattern = ''
    for token in re.split(r'(/\*\*|\*)', key):
        if token == '/**':
            pattern += '(?:/[^/]+)*'
        elif token == '*':
            pattern += '[^/]+'
        else:
            pattern += re.escape(token)
    return re.fullmatch(pattern, fully_qualified_name) is not None


def run_nodes(factories: Sequence[Callable[[], Node]], args: Sequence[str] | None = None,
              threads: int | None = None) -> int:
    """Build the nodes and spin them; return the process exit code.

    The nodes share one :class:`~rclpy.executors.SingleThreadedExecutor`
    unless ``threads`` >= 2 asks for a
    :class:`~rclpy.executors.MultiThreadedExecutor`. Single-threaded is the
    default because the heavy work does not run in callbacks (the detector
    has its own worker thread; a prediction takes about 15 ms), and because
    Jazzy's Python multi-threaded executor delivers messages in bursts
    (ros2/rclpy#1452, fixed upstream by ros2/rclpy#1547): measured here with
    the predictor and the detector in one process on a 1x replay, audio
    blocks arrived up to 0.46 s late (p99 0.35 s) with 2 threads and at most
    3 ms late single-threaded.
    """
    argv = list(sys.argv if args is None else args)
    try:
        files = params_files(argv)
    except StartError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # rcl refuses bad --ros-args with an RCLError: one line, no traceback
        print(f'error: bad --ros-args: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}',
              file=sys.stderr)
        return 2
    nodes: list[Node] = []
    code = 0
    try:
        for make in factories:
            nodes.append(make())
        _report_start(nodes, files)
        if threads is not None and threads >= 2:
            executor: SingleThreadedExecutor | MultiThreadedExecutor = MultiThreadedExecutor(num_threads=threads)
        else:
            executor = SingleThreadedExecutor()
        for n in nodes:
            executor.add_node(n)
        try:
            executor.spin()
        finally:
            executor.shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ParameterException) as exc:
        print(f'error: {exc}', file=sys.stderr)
        code = 2
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    return code


def _report_start(nodes: Sequence[Node], files: dict[str, dict[str, Any]]) -> None:
    names = [n.get_fully_qualified_name() for n in nodes]
    for path, sections in files.items():
        for key in sections:
            if not any(section_matches(key, fqn) for fqn in names):
                nodes[0].get_logger().warning(
                    f"--params-file {path}: section '{key}' applies to no node here ({', '.join(names)}); "
                    "use the fully qualified (remapped) node name or a wildcard such as '/**/<name>:' or '/**:'")
    # -p and '/**' sections reach every node of the process: a key is unknown when no node declares it.
    declared = sorted(set().union(*(set(getattr(n, '_parameters', {})) for n in nodes)))
    unknown: dict[str, list[str]] = {}
    for n in nodes:
        for key in getattr(n, 'override_keys', set)():
            if key not in declared:
                unknown.setdefault(key, []).append(n.get_fully_qualified_name())
    for key, where in unknown.items():
        for line in unknown_overrides([key], declared):
            nodes[0].get_logger().warning(line.replace(' ignored:', f' ignored by {", ".join(where)}:', 1)
                                          if len(nodes) > 1 else line)
    for n in nodes:
        ready = getattr(n, 'ready_line', None)
        n.get_logger().info(ready() if ready is not None else f'{n.get_fully_qualified_name()} ready')


def spin_node(cls: Any, args: Sequence[str] | None = None) -> int:
    """``main`` of a node command: ``--help`` (exit 0, ROS not started), or :func:`run_nodes` for one node."""
    argv = list(sys.argv if args is None else [cls.COMMAND or 'node', *args])
    if wants_help(argv[1:]):
        from squeal_ros.nodes.base import node_help
        sys.stdout.write(node_help(cls))
        return 0
    return run_nodes([cls], argv)
