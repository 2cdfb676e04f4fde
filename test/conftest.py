"""Make the in-tree packages importable when they are not installed (domain tests need no ROS),
and the shared helper modules of test/ (chain_assertions, bags_helpers, ...) importable from the
tests in test/<package>/."""
import pathlib
import sys

TEST_DIR = pathlib.Path(__file__).resolve().parent
ROOT = TEST_DIR.parent
for pkg in sorted((ROOT / "src").iterdir()):
    if (pkg / "setup.py").exists() and str(pkg) not in sys.path:
        sys.path.insert(0, str(pkg))
if str(TEST_DIR) not in sys.path:
    sys.path.insert(0, str(TEST_DIR))


def pytest_configure(config):
    # cells of docs/security.md (tools/security_table.py, tools/security_doc.py)
    config.addinivalue_line("markers", "security(finding, attack, engine, outcome): this test proves "
                                       "the cell attack x engine -> outcome of docs/security.md")
