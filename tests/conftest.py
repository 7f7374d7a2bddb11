import os

# The package sets the XLA CPU flag on import; tests import it first so JAX starts safely.
import wallbot_mjx  # noqa: F401

os.environ.setdefault("MPLBACKEND", "Agg")
