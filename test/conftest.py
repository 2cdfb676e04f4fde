"""Make the in-tree packages importable when they are not installed (domain tests need no ROS)."""
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in sorted((ROOT / "src").iterdir()):
    if (pkg / "setup.py").exists() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))


def pytest_configure(config):
    # cells of docs/security.md (tools/security_table.py, tools/security_doc.py)
    config.addinivalue_line("markers", "security(finding, attack, engine, outcome): this test proves "
                                       "the cell attack x engine -> outcome of docs/security.md")
