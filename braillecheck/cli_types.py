"""The command line's plain option values, converted without pydantic.

typer (0.2x with its own click) converts every option's value through a pydantic ``TypeAdapter``
built for it: importing pydantic and building the adapters is about 0.1 s of CPU, a tenth of the
part of a ``braillecheck inspect`` process that is not the measuring (issue #17). braillecheck's
options are plain: ``str``, ``int``, ``float``, ``bool``, ``Path``, ``List[str]``, ``List[Path]`` and their
``Optional``. :class:`PlainCommand` and :class:`PlainGroup` give each of its options a converter that takes the values
whose conversion is unambiguous (a decimal number, a string, a path) exactly as typer's adapter
would (``tests/test_cli_types.py`` compares the two), and hands every other value to typer's own
adapter, so that an unusual value and every error read as they do in typer. With a typer that
has no such adapters (the click-based releases) it changes nothing.
"""

from __future__ import annotations

import math
import re
import typing
from pathlib import Path

from typer.core import TyperCommand, TyperGroup

try:  # typer's coercion layer (typer >= 0.2x); older releases convert with click and need nothing here
    from typer._click.exceptions import BadParameter
    from typer._coercion import RuntimeParam, build_runtime_param
    from typer._param_types import coerce_cli_path
except ImportError:  # pragma: no cover - another typer: its own conversion throughout
    RuntimeParam = None

#: what typer's adapter must convert: the value is not one of the plain forms below
TYPER = object()
_INT = re.compile(r"[+-]?[0-9]{1,18}\Z")
_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?\Z")


def _text(value) -> bool:
    """A str that pydantic takes as it is (UTF-8 encodable: no lone surrogates of an undecodable argv)."""
    if type(value) is not str:
        return False
    if value.isascii():
        return True
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def plain_value(annotation, value):
    """`value` (a command-line string, or an option's default) as typer converts it to `annotation`
    (str, bool, int, float or List[str]), or :data:`TYPER` where typer's own adapter must decide."""
    if annotation is str:
        return value if _text(value) else TYPER
    if annotation is bool:  # a flag's True or False (typer's adapter would parse a string: "yes", "0", ...)
        return value if type(value) is bool else TYPER
    if annotation is int:
        if type(value) is int:
            return value
        if type(value) is str and _INT.match(value):
            return int(value)
        return TYPER
    if annotation is float:
        if type(value) is float:
            return value if math.isfinite(value) else TYPER
        if type(value) is str and _FLOAT.match(value):
            number = float(value)
            return number if math.isfinite(number) else TYPER
        return TYPER
    if typing.get_origin(annotation) is list and typing.get_args(annotation) == (str,):
        if isinstance(value, (list, tuple)) and all(_text(v) for v in value):
            return list(value)
        return TYPER
    return TYPER


if RuntimeParam is not None:

    class PlainParam(RuntimeParam):
        """typer's conversion of one plain option, the plain values without pydantic."""

        def _path(self, value, param, ctx):
            """`value` as a Path with typer's checks (none of braillecheck's options asks for any), or TYPER."""
            if isinstance(value, Path) or (_text(value) and value):
                try:
                    return coerce_cli_path(value if isinstance(value, Path) else Path(value), self.parameter_info,
                                           path_type=Path, param=param, ctx=ctx)
                except BadParameter:
                    pass  # said by typer's own adapter, in its words
            return TYPER

        def _coerce_value(self, value, param, ctx):
            if self.annotation is Path:
                out = self._path(value, param, ctx)
                if out is not TYPER:
                    return out
            elif self.annotation == list[Path]:
                if isinstance(value, (list, tuple)):
                    out = [self._path(v, param, ctx) for v in value]
                    if not any(v is TYPER for v in out):
                        return out
            else:
                out = plain_value(self.annotation, value)
                if out is not TYPER:
                    return out
            return build_runtime_param(param.type_descriptor)._coerce_value(value, param=param, ctx=ctx)


def _plain_kind(param) -> bool:
    """Whether `param` (a typer parameter) is one :class:`PlainParam` converts."""
    d = getattr(param, "type_descriptor", None)
    if d is None or not hasattr(param, "_runtime_param") or d.file_annotation is not None:
        return False
    info = d.parameter_info
    if info.parser is not None or info.min is not None or info.max is not None:
        return False
    if typing.get_origin(d.validation_annotation) is typing.Annotated:  # metadata typer would validate
        return False
    if d.annotation is Path or d.annotation == list[Path]:
        return info.path_type is None
    return d.annotation in (str, bool, int, float) or (typing.get_origin(d.annotation) is list
                                                 and typing.get_args(d.annotation) == (str,))


def _plain(params) -> None:
    if RuntimeParam is None:
        return
    for p in params:
        try:
            if p is not None and _plain_kind(p) and not isinstance(p._runtime_param, PlainParam):
                p._runtime_param = PlainParam(annotation=p.type_descriptor.annotation,
                                              parameter_info=p.type_descriptor.parameter_info)
        except (AttributeError, TypeError):  # a typer whose internals differ: its own conversion for this option
            continue


class PlainCommand(TyperCommand):
    """A typer command whose plain options are converted by :class:`PlainParam` (see the module)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _plain(self.params)

    def get_help_option(self, ctx):  # made when first asked for
        option = super().get_help_option(ctx)
        _plain([option])
        return option

    def get_short_help_str(self, limit: int = 45) -> str:
        """The command's first sentence in the group's list of commands, whole: the plain help wraps it
        where click would cut it at the terminal's width with '...'."""
        return super().get_short_help_str(limit=1000)


class PlainGroup(TyperGroup):
    """The typer group (the options before the command: --help, --version, --debug), the same way."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        _plain(self.params)

    def get_help_option(self, ctx):
        option = super().get_help_option(ctx)
        _plain([option])
        return option
