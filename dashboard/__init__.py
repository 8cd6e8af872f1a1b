"""skyrisk's widget panel (ipywidgets + ipyleaflet), served in JupyterLab and by Voila.

``from skyrisk.dashboard import Dashboard`` loads the widget libraries on first use only.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {"skyrisk.dashboard.app": ("Dashboard",)})
