"""Import the packages from this source tree (not an older installed copy), here and in the
node processes a run starts (PYTHONPATH), so a bench measures the code it sits next to."""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIRS = [str(p) for p in sorted((ROOT / "src").iterdir()) if (p / "setup.py").exists()]
for _d in reversed(SOURCE_DIRS):
    if _d not in sys.path:
        sys.path.insert(0, _d)
os.environ["PYTHONPATH"] = os.pathsep.join(SOURCE_DIRS + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
