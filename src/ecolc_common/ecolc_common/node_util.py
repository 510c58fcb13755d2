"""Small rclpy helpers shared by the nodes: parameters from dataclass defaults, the
start-up check of every parameter, the standard ``main()`` spin loop, the loop of a
node that ends its run itself (the bridge), and the signal-stopped loop of the bag
executables."""
from __future__ import annotations

import dataclasses
import signal
import sys
import threading
from typing import Callable, Sequence

import rclpy

from ecolc_common.cli import debug_requested, print_user_error, user_error_lines
from ecolc_common.param_check import ParameterError, node_problems, ros_args_problems


def declare_dataclass_params(node, prefix: str, cls, names=None) -> dict:
    """Declare ROS parameters ``<prefix>.<name>`` (``prefix`` "": ``<name>``) with the
    dataclass ``cls`` defaults (the paper's values; a ``default_factory`` is called) and
    return ``{name: value}`` for constructing ``cls``; ``names`` None: every field."""
    fields = cls.__dataclass_fields__
    values = {}
    for name in fields if names is None else names:
        f = fields[name]
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        values[name] = node.declare_parameter(f"{prefix}.{name}" if prefix else name, default).value
    return values


def check_ros_args(args=None) -> None:
    """Before ``rclpy.init``: the ``--ros-args`` parameter arguments rcl would stop on
    with a traceback (a missing or misshapen params file, ``-p x:=`` without a value)
    raise :class:`ParameterError` (:func:`ecolc_common.param_check.ros_args_problems`)."""
    problems = ros_args_problems(sys.argv if args is None else args)
    if problems:
        raise ParameterError(problems=problems)


def check_node_parameters(node) -> None:
    """After a node declared its parameters: an override (``-p``, params file for its
    name or ``/**``, ``parameter_overrides``) of a name it does not declare, or a value
    its ``config/schema`` entry refuses, raises :class:`ParameterError`, every problem
    a line (:func:`ecolc_common.param_check.node_problems`)."""
    declared = {name: param.value for name, param in node._parameters.items()}
    problems = node_problems(node.get_name(), declared, node._parameter_overrides.keys())
    if problems:
        raise ParameterError(problems=problems)


def build_checked(node_class, **kwargs):
    """``node_class(**kwargs)`` whose parameters passed :func:`check_node_parameters`
    (the node is destroyed when they did not)."""
    node = node_class(**kwargs)
    try:
        check_node_parameters(node)
    except ParameterError:
        node.destroy_node()
        raise
    return node


def spin_node(node_class, args=None) -> int:
    """``rclpy.init``, spin one node until Ctrl-C / SIGTERM / shutdown, clean up; exit code 0.

    A user error while the node is built (a parameter of the wrong type, unknown or out
    of its schema's range, an invalid file) is printed as ``error: ...`` lines and gives
    exit code 2 (:mod:`ecolc_common.cli`; ``--debug`` or ``ECOLC_DEBUG=1``: the traceback)."""
    try:
        check_ros_args(args)
        rclpy.init(args=args)
        node = build_checked(node_class)
    except Exception as exc:  # noqa: BLE001 - sorted into user errors and bugs
        rclpy.try_shutdown()
        if debug_requested(args[1:] if args else None) or user_error_lines(exc) is None:
            raise
        return print_user_error(exc)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def spin_until_finished(node_class, args=None) -> int:
    """The ``main()`` of a node that ends its run itself: ``rclpy.init`` without rclpy's
    signal handlers, build the node (its parameters checked), spin it until
    ``node.finished``; SIGINT/SIGTERM make it log the signal and call
    ``node.interrupt()`` (which must finish the run). Returns ``node.exit_code``.

    A user error (a bad ``--ros-args`` parameter argument, a ``ValueError`` while the
    node is built: an invalid parameter or scenario) is printed as ``error: ...`` lines
    and gives exit code 2 (``--debug`` or ``ECOLC_DEBUG=1``: raised)."""
    try:
        check_ros_args(args)
    except ValueError as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"signal": None}
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda got, _frame: stop.__setitem__("signal", got))
    try:
        node = build_checked(node_class)
    except ValueError as exc:
        rclpy.try_shutdown()
        if debug_requested():
            raise
        return print_user_error(exc)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not node.finished:
            if stop["signal"] is not None:
                node.get_logger().info(f"signal {stop['signal']}: shutting down")
                node.interrupt()
                break
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return node.exit_code


def run_until_signal(prog: str, argv: Sequence[str], make_node: Callable[[], object],
                     spin: Callable, close: Callable[[object], None]) -> int:
    """The ``main()`` of an executable whose node must be closed cleanly on SIGINT/SIGTERM.

    ``rclpy.init(args=argv)`` without rclpy's own signal handlers: SIGINT and SIGTERM
    only set a stop flag, so the spin loop ends between callbacks and ``close`` can
    still finish the node's output (a bag's footer, the printed counts). Then
    ``make_node()`` builds the node, which is added to a single-threaded executor, and
    ``spin(executor, node, running)`` spins it, where ``running()`` is false once a
    signal came or rclpy was shut down. A user error from ``make_node`` or ``spin`` (a
    missing bag, an existing output) is printed as ``error: ...`` and gives exit code 2
    (:mod:`ecolc_common.cli`); any other exception is printed as ``<prog>: error: <exc>``
    and gives exit code 1 (``--debug`` or ``ECOLC_DEBUG=1``: raised). In any case
    ``close(node)`` and ``node.destroy_node()`` run if the node was built, and last
    ``rclpy.try_shutdown()``.
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        check_ros_args(argv)
    except ParameterError as exc:
        if debug_requested(list(argv)[1:]):
            raise
        return print_user_error(exc)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    node = None
    try:
        node = make_node()
        check_node_parameters(node)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spin(executor, node, lambda: not stop.is_set() and rclpy.ok())
    except Exception as exc:  # noqa: BLE001 - report, close what was written, fail
        if debug_requested(list(argv)[1:]):
            raise
        if user_error_lines(exc) is not None:
            return print_user_error(exc)
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            close(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
