"""Before anything starts: the runtime, the scenario and the fleet's node list of one launch.

``prepare(options)`` returns the ``Flight`` or raises ``LaunchError`` naming the bad input. It
starts no process and leaves ``os.environ`` alone: the nodes get their environment as a mapping
(``Flight.env``), and what the launcher's own process needs is ``Flight.own_env``, which the
launcher sets for the run only. It does create the output folders, write the composed processes'
params file and design the LQR gains once (``gain_cache``).
"""
from __future__ import annotations

import sys
from pathlib import Path

from .fleet import DEFAULT_COMPOSITION, fleet_nodes, layout_advice
from .flight import Flight, LaunchError, LaunchOptions
from .processes import child_env

#: the files an unrecorded lock-step flight is measured from: (node name, its parameter, the file's
#: name after its namespace, in the log folder)
RECORDS = (("dynamics", "state_record", "state.bin"), ("formation", "reference_record", "reference.bin"),
           ("leader", "reference_record", "reference.bin"))


def prepare(o: LaunchOptions) -> Flight:
    """The ``Flight`` of options ``o``: runtime, scenario, node list, the nodes' environment; with
    ``o.from_records`` the nodes write their records (``RECORDS``) into the log folder, which the
    flight is measured from. LaunchError (exit code 2) on bad input."""
    from tsquad_msgs_py import select as rt_select
    from tsquad_msgs_py.params_file import config_dir

    name = resolve_runtime(o.runtime)
    composition = o.composition or ("none" if o.has_faults else DEFAULT_COMPOSITION)
    out_dir = Path(o.out)
    log_dir = out_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    sc = _scenario(o)
    cfg = config_dir()
    specs = fleet_nodes(sc, sc.path, o.ops, cfg, o.plant, composition)
    node_params, records = _record_params(o, sc, log_dir)
    _apply_node_params(specs, node_params, log_dir)
    _warm_gains(sc, o, specs)
    advice = layout_advice(sc.n_vehicles, composition or "none")
    if advice and not o.quiet:
        print(f"tsquad launch: note: {advice}", file=sys.stderr)
    env = child_env(name)
    f = Flight(sc, o.ops, name, specs, cfg, out_dir, log_dir, float(sc.duration if o.duration is None else o.duration),
               env, o.plant, composition, o.record, o.quiet)
    f.records = records
    # the launcher's own participant: the runtime its messages bind to, the nodes' DDS configuration
    f.own_env = {rt_select.ENV_VAR: name, "CYCLONEDDS_URI": env["CYCLONEDDS_URI"]}
    return f


def resolve_runtime(runtime: str) -> str:
    """``rclpy`` or ``standalone`` for ``runtime`` (``auto`` too); LaunchError if it is not
    available, if this process's messages are bound to the other one, or if ``ROS_DOMAIN_ID``
    is bad (every node reads it)."""
    from tsquad_msgs_py import select as rt_select
    from tsquad_msgs_py.standalone.config import domain_id
    try:
        name = rt_select.resolve(None if runtime == "auto" else runtime)
    except (RuntimeError, ValueError) as exc:
        raise LaunchError(str(exc)) from None
    msg_mod = sys.modules.get("tsquad_msgs_py.msg")
    bound = getattr(msg_mod, "RUNTIME", None) if msg_mod is not None and msg_mod.is_bound() else None
    if bound not in (None, name):     # an embedding process (a test, a notebook) already chose
        raise LaunchError(f"this process's messages are bound to the {bound!r} runtime; "
                          f"a {name!r} launch needs its own process (tsquad launch --runtime {name})")
    try:
        domain_id()
    except ValueError as exc:
        raise LaunchError(f"{exc} (environment)") from None
    return name


def _scenario(o: LaunchOptions):
    """The scenario with the options' follower count, starts and spacing spring; LaunchError naming
    the file and field at fault."""
    from tsquad_formation.scenario import load_scenario, with_overrides
    from tsquad_msgs_py.params_file import ConfigError
    try:
        sc = with_overrides(load_scenario(o.scenario), o.followers, starts=o.starts)
        ks = (o.node_params or {}).get("formation", {}).get("k_spacing")
        if ks is not None:            # the formation nodes get it as a parameter; the offline twin from sc
            from tsquad_formation.logic import reshaped
            sc = reshaped(sc, sc, "k_spacing", ks)
    except (ConfigError, ValueError) as exc:
        raise LaunchError(str(exc)) from None
    return sc


def _record_params(o: LaunchOptions, sc, log_dir: Path) -> tuple[dict, dict | None]:
    """(node parameters, records): with ``o.from_records`` (and no record path given by the user)
    each plant's states and each formation or leader node's references are written where they are
    made, ``logs/quadK_<suffix>``; records is then {parameter: [path per vehicle]}, else None."""
    given = o.node_params or {}
    if not o.from_records or any(given.get(node, {}).get(param) for node, param, _ in RECORDS):
        return given, None
    records, node_params, logs = {}, dict(given), log_dir.resolve()
    for node, param, suffix in RECORDS:
        node_params[node] = {**node_params.get(node, {}), param: str(logs / f"{{ns}}_{suffix}")}
        records[param] = [logs / f"quad{k}_{suffix}" for k in range(sc.n_vehicles)]
    for r in {r for paths in records.values() for r in paths}:
        r.unlink(missing_ok=True)               # a previous flight's: never measured as this one's
    return node_params, records


def _apply_node_params(specs, node_params: dict, log_dir: Path) -> None:
    """Extra parameters per node name ({ns} is replaced by the namespace): on each node spec, and
    for the nodes of composed processes in a params file of their own (``composed_node_params``)."""
    for s_ in specs:
        for key, val in node_params.get(s_.name, {}).items():
            s_.params[key] = val.format(ns=s_.namespace.strip("/")) if isinstance(val, str) else val
    if node_params and any(s_.hosts for s_ in specs):
        composed_node_params(specs, node_params, log_dir)


def composed_node_params(specs, node_params: dict, log_dir: Path) -> None:
    """The per-node-name parameters for nodes hosted in composed processes: a params file with one
    ``/quadK/<name>`` section per hosted node (``{ns}`` formatted), given to every composed process
    (so the offline twin reads them from the params files as the nodes do)."""
    import yaml
    doc = {}
    for s_ in specs:
        for name, ns in (s_.hosts or []):
            vals = {k: (v.format(ns=ns.strip("/")) if isinstance(v, str) else v)
                    for k, v in node_params.get(name, {}).items()}
            if vals:
                doc[f"{ns.rstrip('/')}/{name}"] = {"ros__parameters": vals}
    path = log_dir / "node_params.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=True))
    for s_ in specs:
        if s_.hosts:
            s_.params_files.append(path)


def _warm_gains(sc, o: LaunchOptions, specs) -> None:
    """Design every controller configuration's LQR gains once here, not in every controller at once."""
    from .gain_cache import warm_gain_cache
    designed = warm_gain_cache(sc, o.ops, specs)
    if designed and not o.quiet:
        print(f"tsquad launch: designed the LQR gains of {len(designed)} controller configuration(s) "
              f"once, cached in {designed[0].parent}", file=sys.stderr)
