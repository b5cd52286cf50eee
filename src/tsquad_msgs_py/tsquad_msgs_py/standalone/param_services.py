"""The parameter services every rclpy node has, and ``/parameter_events``, for standalone nodes.

``~/list_parameters ~/get_parameters ~/set_parameters ~/set_parameters_atomically
~/describe_parameters ~/get_parameter_types`` (rcl_interfaces/srv, QoS ``qos_profile_parameters``)
answer as rclpy's ``ParameterService`` does, so ``ros2 param list/get/set/describe/dump`` work
on standalone nodes. Setting goes through :func:`set_parameters_atomically`, rclpy's
``_set_parameters_atomically_common``: read-only, type, range checks, then the node's
``add_on_set_parameters_callback`` callbacks once for the whole list, then the values, one
``rcl_interfaces/msg/ParameterEvent``, then the ``add_post_set_parameters_callback`` callbacks
(one that raises is logged as an error: the set is done). A refused set is
``SetParametersResult(successful=False, reason=...)`` naming the parameter; nothing a client sends
can raise out of the executor.
"""
from __future__ import annotations

from .. import params as P
from .. import qos as Q
from ..param_ext import SetParametersResult, check_range, full_descriptor

#: rmw_qos_profile_parameter_events: reliable, volatile, keep-last 1000
qos_profile_parameter_events = Q.QoSProfile(depth=1000)

_VALUE_FIELD = {
    P.ParameterType.BOOL: "bool_value", P.ParameterType.INTEGER: "integer_value",
    P.ParameterType.DOUBLE: "double_value", P.ParameterType.STRING: "string_value",
    P.ParameterType.BYTE_ARRAY: "byte_array_value", P.ParameterType.BOOL_ARRAY: "bool_array_value",
    P.ParameterType.INTEGER_ARRAY: "integer_array_value", P.ParameterType.DOUBLE_ARRAY: "double_array_value",
    P.ParameterType.STRING_ARRAY: "string_array_value",
}


def _cls(name):
    from ..idl import message_class
    return message_class(name)


# --- conversions ---------------------------------------------------------------------------------
def value_to_msg(type_, value):
    """rcl_interfaces/msg/ParameterValue of a typed value."""
    v = _cls("rcl_interfaces/msg/ParameterValue")()
    t = P.ParameterType(int(type_)) if value is not None else P.ParameterType.NOT_SET
    v.type = int(t)
    if t != P.ParameterType.NOT_SET:
        if t == P.ParameterType.BYTE_ARRAY:
            value = list(bytes(value)) if isinstance(value, (bytes, bytearray)) else [int(b) for b in value]
        elif t == P.ParameterType.DOUBLE:
            value = float(value)
        elif t == P.ParameterType.DOUBLE_ARRAY:
            value = [float(x) for x in value]
        setattr(v, _VALUE_FIELD[t], list(value) if isinstance(value, tuple) else value)
    return v


def value_from_msg(v):
    """(ParameterType, python value) of a ParameterValue; ValueError for an unknown type id."""
    try:
        t = P.ParameterType(int(v.type))
    except ValueError:
        raise ValueError(f"unknown parameter type id {v.type}") from None
    if t == P.ParameterType.NOT_SET:
        return t, None
    value = getattr(v, _VALUE_FIELD[t])
    if t == P.ParameterType.BYTE_ARRAY:
        value = bytes(value)
    return t, value


def parameter_to_msg(p):
    m = _cls("rcl_interfaces/msg/Parameter")()
    m.name = p.name
    m.value = value_to_msg(p.type_, p.value)
    return m


def descriptor_to_msg(name, desc):
    d = full_descriptor(desc)
    m = _cls("rcl_interfaces/msg/ParameterDescriptor")()
    m.name = name
    m.type = int(d.type)
    m.description = d.description or ""
    m.additional_constraints = d.additional_constraints or ""
    m.read_only = bool(d.read_only)
    m.dynamic_typing = bool(d.dynamic_typing)
    FRange, IRange = _cls("rcl_interfaces/msg/FloatingPointRange"), _cls("rcl_interfaces/msg/IntegerRange")
    m.floating_point_range = [FRange(from_value=float(r.from_value), to_value=float(r.to_value), step=float(r.step))
                              for r in d.floating_point_range[:1]]
    m.integer_range = [IRange(from_value=int(r.from_value), to_value=int(r.to_value), step=int(r.step))
                       for r in d.integer_range[:1]]
    return m


def result_to_msg(r):
    return _cls("rcl_interfaces/msg/SetParametersResult")(
        successful=bool(getattr(r, "successful", False)), reason=str(getattr(r, "reason", "") or ""))


# --- setting (rclpy's _set_parameters_atomically_common) ----------------------------------------
def set_parameters_atomically(node, parameter_list) -> SetParametersResult:
    """All or nothing. Raises ParameterNotDeclaredError for an undeclared name (as rclpy);
    every other refusal is an unsuccessful result whose reason names the parameter."""
    fqn = node.get_fully_qualified_name()
    checked, deleted = [], []
    for p in parameter_list:
        name = p.name
        if name not in node._params and not node._allow_undeclared:
            raise P.ParameterNotDeclaredError(f"parameter '{name}' of node '{fqn}' is not declared")
        desc = node._descriptors.get(name)
        if desc is None:
            desc = P.ParameterDescriptor(name=name, dynamic_typing=True)
        if desc.read_only:
            return SetParametersResult(False, f"Trying to set a read-only parameter: {name}.")
        ptype = P.ParameterType(int(getattr(p, "type_", P.type_of(p.value))))
        if ptype == P.ParameterType.NOT_SET or p.value is None:
            if not desc.dynamic_typing:
                return SetParametersResult(
                    False, f"parameter '{name}' of node '{fqn}' is statically typed "
                           f"({P._TYPE_WORD[P.ParameterType(desc.type)]}) and cannot be unset")
            deleted.append(P.Parameter(name, P.ParameterType.NOT_SET))
            continue
        declared = P.ParameterType.NOT_SET if desc.dynamic_typing else P.ParameterType(desc.type)
        try:
            value = P.coerce(name, declared, p.value, "set_parameters")
        except P.ParameterTypeError as exc:
            return SetParametersResult(False, f"Wrong parameter type: {exc}")
        reason = check_range(name, value, desc)
        if reason:
            return SetParametersResult(False, reason)
        checked.append(P.Parameter(name, declared if declared else P.type_of(value), value))
    every = checked + deleted
    for cb in list(node._param_callbacks):
        try:
            res = cb(every)
        except Exception as exc:   # a node's callback must not take the executor down
            names_ = ", ".join(p.name for p in every)
            return SetParametersResult(False, f"on-set-parameters callback of node '{fqn}' raised "
                                              f"{type(exc).__name__} for {names_}: {exc}")
        if res is not None and not getattr(res, "successful", True):
            return SetParametersResult(False, str(getattr(res, "reason", "") or "rejected by the node"))
    new, changed = [], []
    for p in checked:
        (changed if node._params.get(p.name) is not None and node._params[p.name].value is not None
         else new).append(p)
        node._params[p.name] = p
        if p.name not in node._descriptors:
            node._descriptors[p.name] = P.ParameterDescriptor(name=p.name, dynamic_typing=True)
        if p.name == "use_sim_time":
            node._apply_sim_time(bool(p.value))
    for p in deleted:
        node._params.pop(p.name, None)
        node._descriptors.pop(p.name, None)
    publish_event(node, new=new, changed=changed, deleted=deleted)
    _post_set(node, every)
    return SetParametersResult(True, "")


def _post_set(node, every) -> None:
    """rclpy's post-set callbacks, once the set is done; one that raises is logged (the set stands)."""
    for cb in list(node._post_set_callbacks):
        try:
            cb(every)
        except Exception as exc:   # noqa: BLE001 - applied already: say so, keep serving
            names_ = ", ".join(p.name for p in every)
            node.get_logger().error(f"post-set-parameters callback raised {type(exc).__name__} for {names_}: {exc}")


def set_parameters(node, parameter_list) -> list:
    """rclpy's Node.set_parameters: one atomic set per parameter, a result each. As the rclpy
    backend, a wrong type raises ParameterTypeError (and an undeclared name ParameterNotDeclaredError)."""
    results = []
    for p in parameter_list:
        r = set_parameters_atomically(node, [p])
        if not r.successful and r.reason.startswith("Wrong parameter type: "):
            raise P.ParameterTypeError(r.reason[len("Wrong parameter type: "):])
        results.append(r)
    return results


def publish_event(node, new=(), changed=(), deleted=()):
    svc = getattr(node, "_parameter_services", None)
    if svc is not None and (new or changed or deleted):
        svc.publish_event(new, changed, deleted)


# --- the services ---------------------------------------------------------------------------------
class ParameterServices:
    """Created by the standalone Node (``start_parameter_services=True``, rclpy's default): the
    /parameter_events publisher at once, the six services by :meth:`start` when the node is first
    added to an executor (a node answers only while spun). So the node's own topics are announced
    to the graph before its 12 service endpoints, which keeps discovery of the data path (a 13-process
    graph: ~160 more endpoints) as quick as before; the launcher's recording missed t = 0 otherwise."""

    def __init__(self, node):
        self.node = node
        Event = _cls("rcl_interfaces/msg/ParameterEvent")
        self._event_type = Event
        self.events = node.create_publisher(Event, "/parameter_events", qos_profile_parameter_events)
        self.services = []

    def start(self):
        if self.services:
            return
        from ..srv import standalone_service_class as S
        node = self.node
        qos = Q.qos_profile_parameters
        self.services = [node.create_service(S("rcl_interfaces/srv/" + srv), "~/" + name, cb, qos_profile=qos)
                         for srv, name, cb in (
                             ("DescribeParameters", "describe_parameters", self._describe),
                             ("GetParameters", "get_parameters", self._get),
                             ("GetParameterTypes", "get_parameter_types", self._get_types),
                             ("ListParameters", "list_parameters", self._list),
                             ("SetParameters", "set_parameters", self._set),
                             ("SetParametersAtomically", "set_parameters_atomically", self._set_atomically))]

    def publish_event(self, new, changed, deleted):
        ev = self._event_type()
        sec, nsec = divmod(self.node.get_clock().now_ns(), 1_000_000_000)
        ev.stamp.sec, ev.stamp.nanosec = int(sec), int(nsec)
        ev.node = self.node.get_fully_qualified_name()
        ev.new_parameters = [parameter_to_msg(p) for p in new]
        ev.changed_parameters = [parameter_to_msg(p) for p in changed]
        ev.deleted_parameters = [parameter_to_msg(p) for p in deleted]
        self.events.publish(ev)

    # each callback: (request, response) -> response, rclpy's ParameterService semantics
    def _describe(self, request, response):
        out = []
        for name in request.names:
            if name not in self.node._params:
                response.descriptors = []          # rclpy: an unknown name empties the answer
                return response
            out.append(descriptor_to_msg(name, self.node._descriptors[name]))
        response.descriptors = out
        return response

    def _get(self, request, response):
        out = []
        for name in request.names:
            p = self.node._params.get(name)
            if p is None or p.value is None:
                response.values = []
                return response
            out.append(value_to_msg(p.type_, p.value))
        response.values = out
        return response

    def _get_types(self, request, response):
        out = []
        for name in request.names:
            p = self.node._params.get(name)
            if p is None:
                response.types = []
                return response
            out.append(int(p.type_) if p.value is not None else 0)
        response.types = out
        return response

    def _list(self, request, response):
        response.result = list_parameters(self.node, list(request.prefixes), int(request.depth))
        return response

    def _from_msgs(self, msgs):
        out = []
        for m in msgs:
            t, v = value_from_msg(m.value)
            out.append(P.Parameter(m.name, t, v) if v is not None else P.Parameter(m.name, P.ParameterType.NOT_SET))
        return out

    def _guarded_set(self, msgs):
        try:
            return set_parameters_atomically(self.node, self._from_msgs(msgs))
        except P.ParameterNotDeclaredError as exc:
            return SetParametersResult(False, str(exc))
        except (P.ParameterError, ValueError, TypeError) as exc:
            names_ = ", ".join(m.name for m in msgs)
            return SetParametersResult(False, f"cannot set {names_}: {exc}")

    def _set(self, request, response):
        response.results = [result_to_msg(self._guarded_set([m])) for m in request.parameters]
        return response

    def _set_atomically(self, request, response):
        response.result = result_to_msg(self._guarded_set(list(request.parameters)))
        return response


def list_parameters(node, prefixes, depth):
    """rclpy's Node.list_parameters, as rcl_interfaces/msg/ListParametersResult."""
    result = _cls("rcl_interfaces/msg/ListParametersResult")()
    sep = "."
    recursive = not prefixes and depth == 0
    names_, pref = [], []
    for name in node._params:
        if not recursive:
            get_all = not prefixes and name.count(sep) < depth
            if not get_all and not any(
                    name == pr or (name.startswith(pr + sep) and (depth == 0 or name[len(pr) + 1:].count(sep) < depth))
                    for pr in prefixes):
                continue
        names_.append(name)
        i = name.rfind(sep)
        if i != -1 and name[:i] not in pref:
            pref.append(name[:i])
    result.names, result.prefixes = names_, pref
    return result
