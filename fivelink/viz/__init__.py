"""The browser view (meshcat: a self-contained HTML page, or a live server), run files,
and matplotlib figures."""

from .html import write_html
from .runs import Run, load_run, save_run
from .scene import CAMERA_MODES, WalkerScene
from .server import serve

__all__ = ["write_html", "serve", "save_run", "load_run", "Run", "WalkerScene", "CAMERA_MODES"]
