"""The one parameter file of the dynamics model (params.json beside this file).

Every number in params.json is an object {"value", "unit", "source"}; the
loader checks that shape and gives back plain numbers in nested, read-only
sections whose attribute names are the JSON keys (``p.base.mass_kg``), with
``section.source("mass_kg")`` for the note of where a number comes from.

    from perseus.dynamics.params import load_params
    p = load_params()                    # the file beside this module
    p.arm.links[2].length_m              # 0.2
    p.source("arm.links.2.length_m")     # 'Table 2 (Link 3); ...'
"""
import json
import os

from ..errors import FileFormatError

DEFAULT_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "params.json")
SCHEMA = "perseus-dynamics-params/1"
SECTIONS = ("base", "arm", "joints", "gripper", "servo", "end_mass", "fss2", "table", "toro")
KINDS = ("measured", "thesis", "datasheet", "assumed")


class Section:
    """Read-only view of one JSON object: numbers unwrapped, notes kept."""

    def __init__(self, raw, where, source_file):
        values, sources, kinds, ranges = {}, {}, {}, {}
        for key, val in raw.items():
            path = f"{where}.{key}" if where else key
            if isinstance(val, dict) and "value" in val:
                if "source" not in val or not str(val["source"]).strip():
                    raise FileFormatError(f"{path}: a number without a 'source' note", source=source_file)
                values[key] = _number(val["value"], path, source_file)
                sources[key] = val["source"]
                kind = val.get("kind")
                if kind not in KINDS:
                    raise FileFormatError(f"{path}: 'kind' must be one of {', '.join(KINDS)}, not {kind!r}",
                                          source=source_file)
                kinds[key] = kind
                if kind == "assumed":
                    rng = val.get("range")
                    if not (isinstance(rng, list) and len(rng) == 2 and
                            all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in rng)
                            and rng[0] <= values[key] <= rng[1]):
                        raise FileFormatError(f"{path}: an assumed number needs a 'range' [low, high] "
                                              f"around its value {values[key]!r}", source=source_file)
                    ranges[key] = (float(rng[0]), float(rng[1]))
            elif isinstance(val, dict):
                values[key] = Section(val, path, source_file)
            elif isinstance(val, list) and val and all(isinstance(v, dict) for v in val):
                values[key] = tuple(Section(v, f"{path}.{i}", source_file) for i, v in enumerate(val))
            else:
                values[key] = val
        object.__setattr__(self, "_values", values)
        object.__setattr__(self, "_sources", sources)
        object.__setattr__(self, "_kinds", kinds)
        object.__setattr__(self, "_ranges", ranges)
        object.__setattr__(self, "_where", where)

    def __getattr__(self, name):
        try:
            return self._values[name]
        except KeyError:
            raise AttributeError(f"params {self._where or '<root>'} has no '{name}'") from None

    def __setattr__(self, name, value):
        raise AttributeError("params are read-only")

    def __getitem__(self, name):
        return self._values[name]

    def __contains__(self, name):
        return name in self._values

    def keys(self):
        """The JSON keys of this section."""
        return self._values.keys()

    def _leaf(self, dotted, table):
        head, _, rest = dotted.partition(".")
        if not rest:
            if head not in self._sources:
                raise KeyError(f"{self._where}.{head}: not a number with a source")
            return getattr(self, table).get(head)
        child = self._values[head]
        if isinstance(child, tuple):
            idx, _, rest = rest.partition(".")
            child = child[int(idx)]
        return child._leaf(rest, table)

    def source(self, dotted):
        """The source note of a number, by a dotted path below this section."""
        return self._leaf(dotted, "_sources")

    def kind(self, dotted):
        """measured, thesis, datasheet or assumed."""
        return self._leaf(dotted, "_kinds")

    def range(self, dotted):
        """(low, high) of an assumed number, None for the others."""
        return self._leaf(dotted, "_ranges")

    def assumed(self, prefix=""):
        """[(dotted path, value, low, high)] of every assumed number below this section."""
        out = []
        for k, v in self._values.items():
            path = f"{prefix}{k}"
            if k in self._ranges:
                out.append((path, v) + self._ranges[k])
            elif isinstance(v, Section):
                out += v.assumed(path + ".")
            elif isinstance(v, tuple) and v and isinstance(v[0], Section):
                for i, sec in enumerate(v):
                    out += sec.assumed(f"{path}.{i}.")
        return out

    def to_dict(self):
        """Plain values (no notes), nested dicts and lists."""
        out = {}
        for k, v in self._values.items():
            if isinstance(v, Section):
                out[k] = v.to_dict()
            elif isinstance(v, tuple) and v and isinstance(v[0], Section):
                out[k] = [s.to_dict() for s in v]
            else:
                out[k] = v
        return out

    def __repr__(self):
        return f"Section({self._where or '<root>'}: {sorted(self._values)})"


def _number(v, path, source_file):
    """A float, or a tuple of floats; anything else is a clear error."""
    if isinstance(v, bool):
        raise FileFormatError(f"{path}: value must be a number, not {v!r}", source=source_file)
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        return tuple(float(x) for x in v)
    raise FileFormatError(f"{path}: value must be a number or a list of numbers, not {v!r}", source=source_file)


def read_raw(path=None):
    """The parameter file as plain JSON (dicts and lists)."""
    path = path or DEFAULT_PATH
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        raise FileFormatError(f"cannot read parameter file: {e.strerror}", source=path) from None
    except json.JSONDecodeError as e:
        raise FileFormatError(f"not JSON: {e.msg}", line=e.lineno, source=path) from None


def load_params(path=None):
    """Read and check params.json (or `path`): a Section tree of plain numbers."""
    path = path or DEFAULT_PATH
    return from_raw(read_raw(path), path)


def with_values(values, path=None, raw=None):
    """The parameters of `path` (or `raw`) with some numbers replaced: {dotted path: value}.
    A value outside an assumed number's range is allowed (a fitted overlay may leave it)."""
    import copy
    raw = copy.deepcopy(raw if raw is not None else read_raw(path))
    for dotted, v in values.items():
        node = raw
        parts = dotted.split(".")
        for part in parts[:-1]:
            node = node[int(part)] if isinstance(node, list) else node[part]
        leaf = node[parts[-1]]
        leaf["value"] = float(v)
        if "range" in leaf:
            leaf["range"] = [min(leaf["range"][0], float(v)), max(leaf["range"][1], float(v))]
    return from_raw(raw, path or DEFAULT_PATH)


def from_raw(raw, path):
    """A checked Section tree from the parsed JSON of a parameter file."""
    if not isinstance(raw, dict) or raw.get("schema") != SCHEMA:
        raise FileFormatError(f"schema must be {SCHEMA!r}", source=path)
    missing = [s for s in SECTIONS if s not in raw]
    if missing:
        raise FileFormatError(f"missing section(s): {', '.join(missing)}", source=path)
    p = Section(raw, "", path)
    _check(p, path)
    return p


def _check(p, path):
    """Physical sanity: positive masses, lengths and inertias; ordered limits."""
    def positive(sec, key, where):
        if sec[key] <= 0:
            raise FileFormatError(f"{where}.{key} must be > 0, got {sec[key]}", source=path)
    for key in ("mass_kg", "inertia_kgm2", "side_m"):
        for name in ("base", "end_mass", "fss2"):
            positive(p[name], key, name)
    if len(p.arm.links) != 3 or len(p.joints) != 3:
        raise FileFormatError("arm.links and joints must each list the 3 joints R0, R1, R2", source=path)
    for i, link in enumerate(p.arm.links):
        for key in ("length_m", "mass_kg", "inertia_kgm2", "width_m"):
            positive(link, key, f"arm.links.{i}")
        if not 0 <= link.com_offset_m <= link.length_m:
            raise FileFormatError(f"arm.links.{i}.com_offset_m must lie on the link", source=path)
    for i, j in enumerate(p.joints):
        if not j.lower_deg < j.upper_deg:
            raise FileFormatError(f"joints.{i}: lower_deg must be below upper_deg", source=path)
    for key in ("stall_torque_nm", "kp_nm_per_rad", "no_load_speed_rad_s"):
        positive(p.servo, key, "servo")
