"""Shared matplotlib helpers (imported only by the report modules, never by inspect)."""

from __future__ import annotations

import base64
import io


def figure(w=6.0, h=3.2):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(w, h), dpi=100)
    return fig, ax


def png_bytes(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def sheet_map_png(fig, ax, mappable, colour_label: str) -> bytes:
    """Finish a map of the sheet (x along the lines, y down the page, mm) with a colour bar, as PNG bytes."""
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, along the lines)", fontsize=8)
    ax.set_ylabel("y (mm)", fontsize=8)
    ax.tick_params(labelsize=7)
    cb = fig.colorbar(mappable, ax=ax)
    cb.set_label(colour_label, fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return png_bytes(fig)


def data_uri(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")
