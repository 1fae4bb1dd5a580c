"""Strict YAML: the parser and the generic checks every project file format shares.

`parse_yaml` reads one document and reports duplicate keys, which PyYAML silently overwrites;
`Checker` collects one message per problem, `<file>: <field path>: <problem>`, while a format's
own checker (scenarios, config/algorithm.yaml, campaign specs) builds its dataclasses.
"""

from collections.abc import Iterable
import difflib
import math
import numbers
from pathlib import Path
from typing import Any

import yaml
from yaml.reader import ReaderError

from .errors import ConfigError

# Unquoted yes/no/on/off are booleans in YAML 1.1 (what PyYAML reads); say so when it bites.
YAML_BOOLEAN_WORDS = ('yes', 'no', 'on', 'off', 'true', 'false')
# YAML gives lists; callers building documents in code may also pass tuples.
SEQUENCES = (list, tuple)


class StrictLoader(yaml.SafeLoader):
    """A SafeLoader that records duplicate mapping keys, which PyYAML silently overwrites."""

    def __init__(self, stream: bytes | str) -> None:
        super().__init__(stream)
        self.duplicate_keys: list[tuple[Any, int]] = []

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        """Build a mapping as SafeLoader does, noting every key seen twice with its line."""
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == 'tag:yaml.org,2002:merge':
                continue  # '<<' merge keys are expanded by SafeLoader, not duplicates
            try:
                key = self.construct_object(key_node, deep=True)
                hash(key)
            except (yaml.YAMLError, TypeError):
                continue
            if key in seen:
                self.duplicate_keys.append((key, key_node.start_mark.line + 1))
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def parse_yaml(data: bytes | str, where: str) -> tuple[Any, list[str]]:
    """Parse the bytes of one YAML file strictly; return (document, problems).

    `where` names the file in messages. A syntax error, text that is not UTF-8 or more than one
    document gives (None, [message]); duplicate keys give the document and one message each.
    """
    loader = None
    try:
        # The reader decodes in the constructor, so a file that is not UTF-8 fails here.
        loader = StrictLoader(data)
        document = loader.get_single_data()
    except ReaderError as error:
        return None, [f'{where}: byte {error.position}: not valid YAML: not UTF-8 text '
                      f'({error.reason})']
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        place = f'line {mark.line + 1}, column {mark.column + 1}' if mark else 'top level'
        problem = getattr(error, 'problem', None) or str(error)
        return None, [f'{where}: {place}: not valid YAML: {problem}']
    finally:
        if loader is not None:
            loader.dispose()
    problems = [f'{where}: line {line}: duplicate key {key!r} (YAML would keep only the last one)'
                for key, line in loader.duplicate_keys]
    return document, problems


def read_yaml(path: Path) -> tuple[Any, list[str]]:
    """Read and parse one YAML file strictly; return (document, problems) as parse_yaml does.

    Raise ConfigError when the file cannot be read or holds no usable YAML.
    """
    where = str(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ConfigError([f'{where}: top level: cannot read: {error.strerror or error}']) \
            from None
    document, problems = parse_yaml(data, where)
    if problems and document is None:
        raise ConfigError(problems)
    return document, problems


def join(prefix: str, key: object) -> str:
    """Return the field path of `key` under `prefix` ('' at the top level)."""
    return f'{prefix}.{key}' if prefix else str(key)


def describe(value: object) -> str:
    """Spell a YAML value the way the user wrote it, for 'got ...' in messages."""
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return f'{str(value).lower()} (a boolean)'
    if isinstance(value, str):
        return f'{value!r} (a string)'
    if isinstance(value, SEQUENCES):
        return 'a list'
    if isinstance(value, dict):
        return 'a mapping'
    return repr(value)


def looks_numeric(text: str) -> bool:
    """Return whether a string would be a number if it were unquoted."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def fmt(number: float) -> str:
    """Spell a number in messages as the user would write it."""
    return f'{number:g}'


class Checker:
    """Collects the problems of one document; the generic shape and range checks."""

    def __init__(self, where: str, problems: Iterable[str] = ()) -> None:
        self.where = where
        self.problems = list(problems)

    def report(self, field: str, problem: str) -> None:
        """Note one problem of one field."""
        self.problems.append(f'{self.where}: {field}: {problem}')

    # Each check returns the value, or None after reporting a problem.

    def mapping(self, value: Any, field: str, required: tuple[str, ...],
                optional: tuple[str, ...]) -> dict | None:
        """Check a mapping's type and keys; return it, or None if it is not a mapping."""
        if not isinstance(value, dict):
            if value is None and field == 'top level':
                self.report(field, 'the file is empty (no YAML document)')
            else:
                self.report(field, f'must be a mapping, got {describe(value)}')
            return None
        allowed = required + optional
        for key in value:
            if key in allowed:
                continue
            hint = ''
            if isinstance(key, str):
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f' (did you mean {close[0]!r}?)' if close else ''
            prefix = '' if field == 'top level' else field
            self.report(join(prefix, key), f'unknown key{hint}; allowed: {", ".join(allowed)}')
        for key in required:
            if key not in value:
                self.report(join('' if field == 'top level' else field, key),
                            'required key is missing')
        return value

    def number(self, value: Any, field: str) -> float | None:
        """Return a finite number as float; bool is not a number, int is accepted."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            hint = ''
            if isinstance(value, str) and looks_numeric(value):
                hint = '; write it unquoted'
                if 'e' in value.lower():
                    # PyYAML reads 1e3 (no dot) as a string: YAML 1.1 needs 1.0e+3.
                    hint += ', with exponents as 1.0e+3'
            self.report(field, f'must be a number, got {describe(value)}{hint}')
            return None
        try:
            result = float(value)
        except OverflowError:
            result = math.inf
        if not math.isfinite(result):
            self.report(field, f'must be finite, got {value!r}')
            return None
        return result

    def string(self, value: Any, field: str) -> str | None:
        """Return a string; say so when YAML turned an unquoted word into a boolean."""
        if isinstance(value, str):
            return value
        if isinstance(value, bool):
            self.report(field, f'must be a string, got {str(value).lower()}: quote it, YAML '
                               f'reads unquoted {"/".join(YAML_BOOLEAN_WORDS)} as booleans')
        else:
            self.report(field, f'must be a string, got {describe(value)}')
        return None

    def at_least(self, value: float | None, field: str, low: float,
                 strict: bool) -> float | None:
        """Return the value if it is > low (strict) or >= low, else report and return None."""
        if value is None:
            return None
        if value > low or (not strict and value == low):
            return value
        self.report(field, f'must be {">" if strict else ">="} {fmt(low)}, got {fmt(value)}')
        return None

    def angle(self, value: float | None, field: str, low: float, high: float,
              closed_low: bool) -> float | None:
        """Return an angle in [low, high) (closed_low) or (low, high), else report, None."""
        if value is None:
            return None
        inside = (low <= value if closed_low else low < value) and value < high
        if inside:
            return value
        interval = f'{"[" if closed_low else "("}{fmt(low)}, {fmt(high)})'
        self.report(field, f'must be in {interval} deg, got {fmt(value)}')
        return None

    def integer(self, value: Any, field: str, low: float, high: float) -> int | None:
        """Return an integer in [low, high], else report and return None (bool is no integer)."""
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            self.report(field, f'must be an integer, got {describe(value)}')
            return None
        if not low <= value <= high:  # type: ignore[operator]  # Integral: no stubbed <=
            self.report(field, f'must be between {low} and {high}, got {value}')
            return None
        return int(value)
