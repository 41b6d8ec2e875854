"""Suite-wide setup: third-party plugin autoload off, so the machine cannot change results."""

import os

os.environ.setdefault("BAGBOT_DISABLE_PLUGIN_AUTOLOAD", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
