"""Reading a scenario's YAML: numbers as engineers write them, and no document that explodes.

- PyYAML follows YAML 1.1, where ``5.0e4`` and ``1e6`` (an exponent without a sign) are strings.
  With strict types (SPEC 16) a string is not a number, so this loader reads them as floats, as
  YAML 1.2 and JSON do.
- Aliases make a small text stand for a huge document (a "billion laughs" of 677 bytes): the
  composed node graph is measured as it would expand, in O(distinct nodes), before anything is
  constructed, and refused over ``max_bytes``; so is nesting deeper than ``MAX_DEPTH``.
"""

from __future__ import annotations

import json
import re

import yaml

MAX_DEPTH = 64
_EXPONENT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


# Python refuses to turn more than this many digits into an int (a denial-of-service guard)
MAX_DIGITS = 4300


def too_long(digits: str) -> str:
    """What a document gets for an integer Python will not convert: a string the schema refuses by
    its field ("Input should be a valid number"), never a ValueError with no field."""
    return f"<an integer of {len(digits.lstrip('+-'))} digits>"


class _Loader(yaml.SafeLoader):
    def construct_yaml_int(self, node: yaml.ScalarNode) -> object:
        text = str(node.value).replace("_", "")
        if len(text.lstrip("+-")) > MAX_DIGITS:
            return too_long(text)
        return super().construct_yaml_int(node)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict:
        # a key given twice is refused with its line, instead of the last one silently winning
        if isinstance(node, yaml.MappingNode):
            seen: set = set()
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    if key_node.value in seen:
                        raise yaml.constructor.ConstructorError(
                            None, None, f"duplicate key {key_node.value!r}", key_node.start_mark)
                    seen.add(key_node.value)
        return super().construct_mapping(node, deep)


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT, list("-+0123456789."))


YAMLError = yaml.YAMLError      # what a malformed document raises, for readers that do not import yaml


class DocumentTooLarge(ValueError):
    """The document expands beyond the size limit or nests too deep."""


MAX_LINES = 100_000     # paths whose line is kept: a document's first ones, enough for any message


def load(text: str, max_bytes: int, lines: dict[str, int] | None = None) -> object:
    """The document of ``text``, or :class:`DocumentTooLarge` / ``yaml.YAMLError``; ``lines``, when
    given, is filled with the line (1-based) of every field and list item by its path
    (``bodies[1].mass``), for messages that point into the file."""
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = _expanded(node, max_bytes)
        if size > max_bytes:
            raise DocumentTooLarge(f"the document expands to more than {max_bytes} bytes (its aliases repeat"
                                   " what they name)")
        if lines is not None:
            _lines(node, "", lines)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_json(text: str) -> object:
    """A JSON document, with a key given twice refused (``ValueError`` naming it) and an integer
    of more digits than Python converts given to the schema to refuse by its field."""
    def pairs(items: list[tuple[str, object]]) -> dict:
        out: dict = {}
        for key, value in items:
            if key in out:
                raise ValueError(f"duplicate key {key!r}")
            out[key] = value
        return out

    return json.loads(text, object_pairs_hook=pairs,
                      parse_int=lambda digits: too_long(digits) if len(digits.lstrip("-")) > MAX_DIGITS else int(digits))


def _lines(node: yaml.Node, path: str, out: dict[str, int]) -> None:
    """The line of each key and item below ``node`` into ``out`` (a shared alias once, at its first place)."""
    stack = [(node, path)]
    seen: set[int] = set()
    while stack and len(out) < MAX_LINES:
        node, path = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            for i, child in enumerate(node.value):
                out.setdefault(f"{path}[{i}]", child.start_mark.line + 1)
                stack.append((child, f"{path}[{i}]"))
        elif isinstance(node, yaml.MappingNode):
            for key, child in node.value:
                if isinstance(key, yaml.ScalarNode):
                    at = f"{path}.{key.value}" if path else str(key.value)
                    out.setdefault(at, key.start_mark.line + 1)
                    stack.append((child, at))


def _expanded(root: yaml.Node, max_bytes: int) -> int:
    """Bytes the document would take written out without aliases (about: scalars and punctuation)."""
    memo: dict[int, int] = {}

    def size(node: yaml.Node, depth: int) -> int:
        if depth > MAX_DEPTH:
            raise DocumentTooLarge(f"the document nests deeper than {MAX_DEPTH} levels")
        key = id(node)
        if key in memo:
            return memo[key]
        memo[key] = max_bytes + 1          # a node reached again while being measured: a cycle
        if isinstance(node, yaml.ScalarNode):
            total = len(node.value) + 2
        elif isinstance(node, yaml.SequenceNode):
            total = 2 + sum(size(child, depth + 1) for child in node.value)
        else:
            total = 2 + sum(size(k, depth + 1) + size(v, depth + 1) for k, v in node.value)
        memo[key] = total = min(total, max_bytes + 1)
        return total

    return size(root, 1)


def dump(doc: object) -> str:
    """A scenario document as YAML, keys in their order (``jettison calibrate``'s output)."""
    return yaml.safe_dump(doc, sort_keys=False)
