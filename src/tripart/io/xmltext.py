"""XML attribute values for the files tripart writes itself (VTU, PVTU, XDMF)."""

from __future__ import annotations

from html import escape

__all__ = ["quoteattr"]


def quoteattr(value: str) -> str:
    """``value`` as a double-quoted XML attribute value: ``& < > " '`` escaped (the
    standard library's :func:`html.escape`), and tabs and line breaks as character
    references, so they survive the parser's normalization of attribute values. (The
    XML one, ``xml.sax.saxutils.quoteattr``, imports ``urllib.request``, ``http`` and
    ``ssl``: 50 to 100 ms of every command's start.)"""
    out = escape(value, quote=True)
    return '"' + out.replace("\t", "&#9;").replace("\n", "&#10;").replace("\r", "&#13;") + '"'
