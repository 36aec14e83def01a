import os
import tempfile

import matplotlib

matplotlib.use("Agg")

# compiled code of the tests goes to a private cache, never the user's
os.environ.setdefault(
    "EIGENGAIT_CACHE", os.path.join(tempfile.gettempdir(), "eigengait-test-cache")
)
