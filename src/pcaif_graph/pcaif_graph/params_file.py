"""ROS params files: the one ``pcaif graph run`` writes for the nodes, and the sections of a
user's file that apply to each node."""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import yaml

from pcaif_model.parameters import closest

__all__ = ["write_params", "merge_user_params"]


def write_params(path: Path, per_node: Mapping[str, Mapping[str, Any]], namespace: str) -> Path:
    """A ROS params file with one section per node (fully qualified names)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc = {f"{ns}/{name}": {"ros__parameters": params} for name, params in per_node.items() if params}
    path.write_text(yaml.dump(doc, Dumper=_NoAliasDumper, sort_keys=True))
    return path


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's params parser refuses YAML aliases, which PyYAML writes for values shared by nodes."""

    def ignore_aliases(self, data: Any) -> bool:
        return True


def merge_user_params(path: str | None, declared: Mapping[str, Collection[str]]) -> dict[str, dict[str, Any]]:
    """Sections of a user params file applying to each node of ``declared`` (node -> the names of
    its parameters): '/**', then 'name', '/**/name', '/<ns>/name' (later ones win). A '/**' value
    goes to the nodes that declare it. Refused (ValueError naming the closest valid name): a section
    for no node of the graph, a parameter no node of its section declares."""
    out: dict[str, dict[str, Any]] = {n: {} for n in declared}
    if not path:
        return out
    try:
        doc = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read params file {path}: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"params file {path}: expected a mapping of node names to ros__parameters")
    everyone = sorted({name for names in declared.values() for name in names})
    for key, section in doc.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"params file {path}: section {key!r} has no ros__parameters")
        values = section["ros__parameters"] or {}
        if not isinstance(values, dict):
            raise ValueError(f"params file {path}: section {key!r}: ros__parameters is no mapping")
        last = str(key).rstrip("/").split("/")[-1]
        if key in ("/**", "**"):
            for name, value in values.items():
                takers = [n for n, names in declared.items() if name in names]
                if not takers:
                    raise ValueError(f"params file {path}: section {key!r}: {name!r} is no parameter of any node of "
                                     f"the graph{closest(str(name), everyone)}")
                for n in takers:
                    out[n][name] = value
            continue
        if last not in declared:
            raise ValueError(f"params file {path}: section {key!r} is for no node of the graph"
                             f"{closest(last, declared)}; the nodes are {', '.join(declared)} (or /** for all)")
        for name, value in values.items():
            if name not in declared[last]:
                raise ValueError(f"params file {path}: section {key!r}: {name!r} is no parameter of {last}"
                                 f"{closest(str(name), declared[last])}")
            out[last][name] = value
    return out
