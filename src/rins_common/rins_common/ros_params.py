"""ROS parameters from configuration keys: the one ROS-aware module of rins_common.

Nodes declare their scenario keys as parameters with descriptors (description
with unit, range) generated from the same :class:`~rins_common.config.Key`
objects that validate scenario YAML, then validate the values into the package's
frozen dataclass and refuse to start on a bad value. Parameter names are the
dotted scenario keys (``gyro.bias_deg_h``, ``gyro.misalignment_arcsec.xz``), so a
ROS parameters file may nest them exactly like the scenario YAML.
"""
from __future__ import annotations

import gc
import math
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from . import topics
from .config import MISALIGNMENT_KEYS, Key, Section, iter_keys
from .options import RuntimeOptions

# QoS of the rins graph, chosen once (see rins_common.topics for the protocol):
#: sample and output topics: reliable, deeper than the flow window, volatile
SAMPLE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=topics.SAMPLE_QUEUE_DEPTH, durability=DurabilityPolicy.VOLATILE)
#: /rins/scenario, /rins/imu/error_model: a late subscriber still gets them
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                       depth=topics.CLOCK_QUEUE_DEPTH)
ACK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                     depth=topics.ACK_QUEUE_DEPTH)
#: /tf: tf2's dynamic-broadcaster QoS (reliable, volatile), as deep as the sample topics
#: so the recorder loses no transform when the clock releases a whole flow window at once
#: (depth is not part of QoS matching: RViz's and Foxglove's subscriptions match it)
TF_QOS = SAMPLE_QOS
#: /tf_static and /robot_description: tf2's static broadcaster and robot_state_publisher
#: (reliable, transient local, depth 1), so a viewer started later still gets them
TF_STATIC_QOS = LATCHED_QOS

_TYPES = {"float": ParameterType.PARAMETER_DOUBLE, "int": ParameterType.PARAMETER_INTEGER,
          "str": ParameterType.PARAMETER_STRING, "choice": ParameterType.PARAMETER_STRING,
          "bool": ParameterType.PARAMETER_BOOL, "vec3": ParameterType.PARAMETER_DOUBLE_ARRAY}


def _descriptor(key: Key, name: str, unit_doc: str | None = None) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, type=_TYPES.get(key.kind, ParameterType.PARAMETER_DOUBLE),
                            description=unit_doc or key.doc,
                            additional_constraints="allowed: " + key.allowed(), read_only=True,
                            dynamic_typing=True)  # 100 and 100.0 both accepted; the dataclass validates
    lo = -math.inf if key.lo is None else key.lo
    hi = math.inf if key.hi is None else key.hi
    if key.kind in ("float", "misalign") and math.isfinite(lo) and math.isfinite(hi):
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    if key.kind == "int" and math.isfinite(lo) and math.isfinite(hi):
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
    return d


def declare_section(node: Node, section: Section, prefix: str = "") -> dict[str, Any]:
    """Declare every key of ``section`` on ``node``; return the values as a nested dict.

    The dict has the shape of the scenario YAML section, ready for the package's
    ``from_dict`` (which validates and raises ``UserError`` naming the key).
    ``prefix`` (e.g. ``"site"``) namespaces the parameters.
    """
    out: dict[str, Any] = {}
    for path, key in iter_keys(section):
        name = f"{prefix}.{path}" if prefix else path
        if key.kind == "misalign":
            sub = {}
            for m in MISALIGNMENT_KEYS:
                default = float((key.default or {}).get(m, 0.0))
                p = node.declare_parameter(f"{name}.{m}", default,
                                           _descriptor(key, f"{name}.{m}", f"{key.doc} ({m})"))
                sub[m] = p.value
            value: Any = sub
        else:
            default = key.default       # None: "derived from other keys" (NOT_SET)
            if key.kind == "vec3" and default is not None:
                default = [float(v) for v in default]
            elif key.kind == "float" and default is not None:
                default = float(default)
            p = node.declare_parameter(name, default, _descriptor(key, name))
            value = p.value
            if key.kind == "vec3" and value is not None:
                value = list(value)
        _set(out, path.split("."), value)
    return out


def _set(d: dict[str, Any], parts: list[str], value: Any) -> None:
    for p in parts[:-1]:
        d = d.setdefault(p, {})
    d[parts[-1]] = value


def reject_undeclared(node: Node) -> None:
    """Refuse a parameter override (``-p``, a parameters file) that ``node`` does not declare.

    ROS ignores such overrides silently, so a misspelt or mis-prefixed key
    (``imu.rate_hz`` for the IMU node's ``rate_hz``) would run with the default without
    a word. Call it after every ``declare_section`` of the node.

    Raises
    ------
    UserError
        Naming the parameter, its value, the likely intended names and what is allowed.
    """
    import difflib

    from .errors import UserError

    overrides = getattr(node, "_parameter_overrides", {})  # rclpy keeps them only here
    unknown = sorted(n for n in overrides if not node.has_parameter(n))
    if not unknown:
        return
    name = unknown[0]
    declared = sorted(node.list_parameters([], 0).names)
    guess = [d for d in declared if name.endswith("." + d) or d.endswith("." + name)]
    guess += [d for d in difflib.get_close_matches(name, declared, n=3, cutoff=0.75)
              if d not in guess]
    groups = sorted({d.split(".", 1)[0] + (".*" if "." in d else "") for d in declared})
    raise UserError(f"{name}: unknown parameter of node '{node.get_name()}' (value "
                    f"{overrides[name].value!r}); "
                    + (f"did you mean {' or '.join(guess)}? " if guess else "")
                    + "allowed: " + ", ".join(groups))


def param_error_line(exc: Exception, schema: Section) -> str:
    """One line naming the parameter, the value and what is allowed, from rclpy's
    range-check exception (``ParameterException``) of a node whose keys are ``schema``."""
    from .config import find_key
    from .errors import UserError

    text = " ".join(str(exc).split())
    name = text.rsplit(": ", 1)[-1]
    key = None
    for candidate in (name, name.rsplit(".", 1)[0]):   # misalignment terms: ...arcsec.xz
        try:
            key = find_key(schema, candidate)
            break
        except UserError:
            continue
    if isinstance(key, Key):
        value = text.split("(", 1)[-1].split(")", 1)[0]
        return f"{name}: {value} is out of range; expected {key.allowed()}"
    return f"bad parameter: {text}"


def use_sim_clock(node: Node, on_clock) -> Any:
    """Switch ``node`` to simulated time with ONE ``/clock`` subscription; return it.

    ``use_sim_time = true`` makes rclpy's TimeSource subscribe ``/clock`` (best effort,
    depth 1) besides the node's own reliable subscription that the flow control needs,
    so every clock step would wake the node twice and cost the orchestrator one more
    delivery per node: about 0.25 ms of CPU each here, at 200 clock steps a second on two
    cores. The node's subscription (:data:`CLOCK_QOS`) therefore also feeds the TimeSource
    (``node.get_clock()`` still follows ``/clock``, before ``on_clock`` runs) and the
    TimeSource's own subscription is removed. Uses the TimeSource of rclpy 7.1 (Jazzy,
    pinned); ``test_ros_params`` checks the node has one ``/clock`` subscription and a
    clock that follows it.
    """
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock as ClockMsg

    node.set_parameters([Parameter("use_sim_time", value=True)])
    source = node._time_source
    if source._clock_sub is not None:
        node.destroy_subscription(source._clock_sub)
        source._clock_sub = None
    feed = source.clock_callback

    def callback(msg: ClockMsg) -> None:
        feed(msg)
        on_clock(msg)

    return node.create_subscription(ClockMsg, topics.CLOCK, callback, CLOCK_QOS)


def freeze_heap() -> None:
    """Call once start-up is done: what exists then (modules, the node, its kernels) lives
    for the whole run, so it is moved out of the cyclic garbage collector's sight and a
    full collection during the run costs microseconds instead of milliseconds (it was a
    latency spike at a paced ``--speed``: bench/bench_graph.py)."""
    gc.collect()
    gc.freeze()


def make_executor(context: Any, executor: str = "events") -> Any:
    """The executor of every rins process (nodes, recorder, orchestrator) on ``context``.

    ``executor`` is :attr:`rins_common.options.RuntimeOptions.executor` (``RINS_EXECUTOR``):
    ``events``, rclpy's EventsExecutor, about 14-35 us per received message here against
    110-145 us for the SingleThreadedExecutor of ``rclpy.spin``, which is what lets the
    graph run at 20x and more (measured by bench/bench_graph.py); ``single``, the classic
    SingleThreadedExecutor. Spin either with ``spin_once`` in a loop: ``EventsExecutor.spin()``
    of this Jazzy wheel busy-loops without running timers.
    """
    if executor == "single":
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def spin(node, executor: str = "events") -> None:
    """Spin ``node`` until its context shuts down (SIGINT/SIGTERM) on the executor of
    :func:`make_executor`, in a ``spin_once`` loop."""
    ex = make_executor(node.context, executor)
    ex.add_node(node)
    try:
        while node.context.ok():
            ex.spin_once(timeout_sec=0.1)
    finally:
        ex.shutdown(timeout_sec=1.0)


def run_node(make_node, name: str, schema: Section, args: list[str] | None = None,
             options: RuntimeOptions | None = None) -> int:
    """The Jazzy main loop of a rins node: 0 after a clean shutdown, 2 on a bad parameter.

    ``make_node()`` builds the node (after ``rclpy.init``); a :class:`UserError` or an
    rclpy ``ParameterException`` while building it is logged as ONE line (no traceback)
    and the process exits 2, so a node started by hand with a bad value refuses to start.
    ``options``: the process's settings; None reads them here, once
    (:func:`rins_common.options.from_environ`: a bad value is the same one-line exit 2).
    """
    import os

    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.logging import get_logger

    from .errors import UserError
    from .options import from_environ

    try:
        opts = from_environ(os.environ) if options is None else options
    except UserError as exc:
        get_logger(name).error(str(exc))
        return 2
    rclpy.init(args=args)
    status = 0
    node = None
    try:
        node = make_node()
        freeze_heap()
        spin(node, opts.executor)
    except UserError as exc:
        get_logger(name).error(str(exc))
        status = 2
    except ParameterException as exc:
        get_logger(name).error(param_error_line(exc, schema))
        status = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
