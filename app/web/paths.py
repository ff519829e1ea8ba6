"""Where the frontend lives, and the URL of the bundled plotly.js."""

from __future__ import annotations

from pathlib import Path

import plotly

FRONTEND_DIR = Path(__file__).resolve().parents[2] / "frontend"
TEMPLATE_DIR = FRONTEND_DIR / "templates"
STATIC_DIR = FRONTEND_DIR / "static"

PLOTLY_JS = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
PLOTLY_URL = f"/static/vendor/plotly-{plotly.__version__}.min.js"  # versioned: cached forever
