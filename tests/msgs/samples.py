"""Deterministic, non-default sample of every message type (shared by tests and child processes)."""
from tsquad_msgs_py import defs
from tsquad_msgs_py.fieldtype import parse
from tsquad_msgs_py.idl import message_class

_INT_RANGE = {"int8": 100, "uint8": 200, "int16": 30000, "uint16": 60000, "byte": 200, "char": 200}


def _value(base, k):
    if base == "string":
        return f"s{k}-ü"
    if base == "bool":
        return k % 2 == 1
    if base in ("float32",):
        return float(k) + 0.5
    if base == "float64":
        return k + 0.123456789
    if base.startswith("int"):
        return -(k % _INT_RANGE.get(base, 2**31 - 1)) - 1 if k % 3 else k % _INT_RANGE.get(base, 10**9)
    if base.startswith("uint") or base in ("byte", "char"):
        return k % _INT_RANGE.get(base, 2**32 - 1)
    raise ValueError(base)


def sample(type_name, seed=1, resolve=message_class):
    """Standalone struct by default; ``resolve=tsquad_msgs_py.msg.by_type_name`` gives the
    selected runtime's class (rclpy messages under TSQUAD_RUNTIME=rclpy) with the same values."""
    counter = [seed * 1000]

    def build(name):
        cls = resolve(name)
        # rclpy's byte fields hold 1-byte bytes objects (given ints it serializes garbage)
        rclpy_bytes = getattr(cls, "_ros_type_name", None) is None
        kw = {}
        for f in defs.MESSAGES[name]:
            ft = parse(f[1])

            def one():
                counter[0] += 1
                if ft.is_nested:
                    return build(ft.base)
                v = _value(ft.base, counter[0])
                return bytes([v]) if rclpy_bytes and ft.base == "byte" else v
            if ft.container == "array":
                kw[f[0]] = [one() for _ in range(ft.size)]
            elif ft.container:    # two elements, or the bound of a bounded sequence if smaller
                kw[f[0]] = [one() for _ in range(min(2, ft.size) if ft.container == "bounded_sequence" else 2)]
            else:
                kw[f[0]] = one()
        return cls(**kw)
    return build(type_name)


def topic_for(type_name):
    return "/types/" + type_name.replace("/msg/", "_").replace("/", "_")


def runtime_sample(type_name, seed=1):
    """:func:`sample` built from the classes of the runtime this process selected."""
    from tsquad_msgs_py.msg import by_type_name
    return sample(type_name, seed, by_type_name)
