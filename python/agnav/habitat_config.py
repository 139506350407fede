"""habitat-lab's ``habitat.config.default``: ``Config`` (yacs's CfgNode with
new keys allowed, as habitat's is) and ``get_config(config_paths, opts)``
over habitat-lab 0.1.7's defaults and VLN-CE's additions
(:data:`agnav.config.DEFAULTS`), so a harness's own ``default.py`` (which
builds on ``get_config()``) and its task yamls load without yacs or habitat.
``merge_from_file`` reads YAML with PyYAML (Debian: python3-yaml).
"""
from __future__ import annotations

import ast
import copy
from typing import Any, Dict, List, Optional, Union

from .config import DEFAULTS

CONFIG_FILE_SEPARATOR = ","


class Config(dict):
    """yacs's CfgNode as habitat uses it: a dict with attribute access,
    ``freeze()``/``defrost()``, ``clone()``, ``merge_from_file``,
    ``merge_from_other_cfg``, ``merge_from_list``; new keys are allowed.
    ``declared``: the keys set by attribute in code (a harness's default.py),
    which agnav's config check takes as the harness's own schema."""

    def __init__(self, init_dict: Optional[Dict[str, Any]] = None, key_list: Optional[List[str]] = None,
                 new_allowed: bool = True) -> None:
        super().__init__()
        object.__setattr__(self, "_frozen", False)
        # Keys a harness's code sets (``_C.TASK.POSITION = CN()`` in its
        # default.py) are its schema; keys only a yaml or opts brings are not.
        object.__setattr__(self, "declared", set())
        for key, value in (init_dict or {}).items():
            self[key] = Config(value) if isinstance(value, dict) and not isinstance(value, Config) else value

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name: str, value: Any) -> None:
        if self._frozen:
            raise AttributeError(f"Attempted to set {name} to {value}, but Config is immutable")
        self[name] = Config(value) if isinstance(value, dict) and not isinstance(value, Config) else value
        self.declared.add(name)

    def freeze(self) -> None:
        """Makes this node and its children immutable."""
        self._set_frozen(True)

    def defrost(self) -> None:
        """Makes this node and its children mutable."""
        self._set_frozen(False)

    def _set_frozen(self, frozen: bool) -> None:
        object.__setattr__(self, "_frozen", frozen)
        for value in self.values():
            if isinstance(value, Config):
                value._set_frozen(frozen)

    def is_frozen(self) -> bool:
        """Whether the node is immutable."""
        return self._frozen

    def clone(self) -> "Config":
        """A deep copy (frozen as this one is, as yacs's; declared keys kept)."""
        return copy.deepcopy(self)

    def merge_from_other_cfg(self, cfg_other: Dict[str, Any]) -> None:
        """Overlays another node's keys (new keys allowed)."""
        if self._frozen:
            raise AttributeError("Attempted to merge into an immutable Config")
        for key, value in cfg_other.items():
            if isinstance(value, dict) and isinstance(self.get(key), Config):
                self[key].merge_from_other_cfg(value)
            else:
                self[key] = Config(value) if isinstance(value, dict) else copy.deepcopy(value)

    def merge_from_file(self, cfg_filename: str) -> None:
        """Overlays a YAML file (PyYAML)."""
        try:
            import yaml
        except ImportError:
            raise ImportError("Config.merge_from_file reads YAML with PyYAML (Debian: "
                              "python3-yaml)") from None
        with open(cfg_filename) as f:
            self.merge_from_other_cfg(yaml.safe_load(f) or {})

    def merge_from_list(self, cfg_list: List[Any]) -> None:
        """Overlays ["A.B", value, ...] pairs; string values are read as Python
        literals when they are one, as yacs does."""
        if len(cfg_list) % 2:
            raise ValueError(f"Override list has odd length: {cfg_list}; it must be key, value pairs")
        for full_key, value in zip(cfg_list[0::2], cfg_list[1::2]):
            node = self
            *parents, leaf = full_key.split(".")
            for part in parents:
                if not isinstance(node.get(part), Config):
                    raise KeyError(f"Non-existent key: {full_key}")
                node = node[part]
            if node.is_frozen():
                raise AttributeError(f"Attempted to set {full_key}, but Config is immutable")
            node[leaf] = _decode(value)

    def dump(self) -> str:
        """The node as YAML."""
        import yaml
        return yaml.safe_dump(_plain(self))


def _plain(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: _plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_plain(v) for v in node]
    return node


def _decode(value: Any) -> Any:
    if not isinstance(value, str):
        return value
    try:
        return ast.literal_eval(value)
    except (ValueError, SyntaxError):
        return value


CN = Config


def get_config(config_paths: Optional[Union[List[str], str]] = None,
               opts: Optional[List[Any]] = None) -> Config:
    """habitat-lab's get_config: the defaults, overlaid by each of config_paths
    (a list, or one string of comma-separated paths) and then opts; frozen."""
    config = Config(copy.deepcopy(DEFAULTS))
    if config_paths:
        if isinstance(config_paths, str):
            config_paths = config_paths.split(CONFIG_FILE_SEPARATOR)
        for path in config_paths:
            config.merge_from_file(path)
    if opts:
        config.merge_from_list(opts)
    config.freeze()
    return config
