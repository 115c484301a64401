"""The orchestrator of ``./rins run`` and ``./rins replay``: the node graph in simulated time.

One concern per module, the arrows pointing down:

* :mod:`.session` — one run or replay from its inputs to its exit status: the ROS domain,
  the parameters files, the children and the flow control of the session
  (:func:`~.session.execute`), and the ``--speed`` / ``--bag`` helpers of the commands;
* :mod:`.conclusion` — after the graph: the bag closed or recovered, the summary, the
  report plots, the exit status;
* :mod:`.runtime` — :class:`~.runtime.Graph`, one run of the processes: the orchestrator's
  node, readiness, the clock loop, failure and signal handling, the ordered stop; its
  result, :class:`~.runtime.Outcome`;
* :mod:`.flow` — :class:`~.flow.FlowControl`, the orchestrator's side of the flow-control
  protocol (ROS-free), and the window :func:`~.flow.flow_window_ns`;
* :mod:`.supervision` — the node processes: :class:`~.supervision.NodeSpec`, the
  commands, :class:`~.supervision.Child` (own session, ``PR_SET_PDEATHSIG``, log file),
  the stop sequence, :func:`~.supervision.describe_exit`.

docs/orchestrator.md describes the process model, the protocol and the stop from the
user's side.
"""
