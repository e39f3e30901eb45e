"""Process entry point shared by the node modules.

Starts rclpy, builds the node, spins it until SIGINT or SIGTERM (rclpy's
signal handlers, installed by :func:`rclpy.init`, shut the context down on
both; :class:`~rclpy.executors.ExternalShutdownException` ends the spin),
and tears everything down. A bad start-up parameter (command line or
``--params-file``) ends the process with exit code 2 and a message naming
the parameter, the value and the allowed range.
"""
from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from squeal_ros.validation import ParameterError

__all__ = ['run_nodes', 'spin_node']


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
    rclpy.init(args=list(args) if args is not None else None)
    nodes: list[Node] = []
    code = 0
    try:
        for make in factories:
            nodes.append(make())
        executor: Executor
        if threads is not None and threads >= 2:
            executor = MultiThreadedExecutor(num_threads=threads)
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


def spin_node(factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """:func:`run_nodes` for one node."""
    return run_nodes([factory], args)
