"""ROS params files: the one ``pcaif graph run`` writes for the nodes, and the sections of a
user's file that apply to each node."""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import yaml



__all__ = ["write_params", "merge_user_params"]


def write_params(path: Path, per_node: dict[str, dict], namespace: str) -> Path:
    """A ROS params file with one section per node (fully qualified names)."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    doc = {f"{ns}/{name}": {"ros__parameters": params} for name, params in per_node.items() if params}
    path.write_text(yaml.dump(doc, Dumper=_NoAliasDumper, sort_keys=True))
    return path


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's params parser refuses YAML aliases, which PyYAML writes for values shared by nodes."""

    def ignore_aliases(self, data) -> bool:
        return True


def merge_user_params(path: Optional[str], names: Sequence[str]) -> dict[str, dict]:
    """Sections of a user params file applying to each node: '/**', then 'name', '/**/name',
    '/<ns>/name' (later ones win)."""
    out: dict[str, dict] = {n: {} for n in names}
    if not path:
        return out
    try:
        doc = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read params file {path}: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"params file {path}: expected a mapping of node names to ros__parameters")
    for key, section in doc.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"params file {path}: section {key!r} has no ros__parameters")
        last = str(key).rstrip("/").split("/")[-1]
        for n in names:
            if key in ("/**", "**") or last == n:
                out[n].update(section["ros__parameters"] or {})
    return out
