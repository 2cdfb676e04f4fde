import importlib.util
import os
import sys

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py as _build_py

PACKAGE = "poi_chain"
HERE = os.path.dirname(os.path.abspath(__file__))


class build_py(_build_py):
    """Also compile the decision contracts from their Vyper source into the build dir
    (poi_chain/contract/artifacts/<mode>.json). Without vyper in the build environment
    (e.g. pip's isolated build) it only warns: load_artifact() then compiles on demand."""

    def run(self):
        super().run()
        spec = importlib.util.spec_from_file_location(
            "_poi_contract_build", os.path.join(HERE, PACKAGE, "contract", "build.py"))
        build = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = build
        spec.loader.exec_module(build)  # stdlib + vyper only; does not import the package
        try:
            import vyper  # noqa: F401
        except ImportError:
            self.warn("vyper not importable: decision-contract artifacts not built "
                      "(compiled on first use instead)")
            return
        out = os.path.join(self.build_lib, PACKAGE, "contract", "artifacts")
        if not self.dry_run:
            for path in build.build_all(out):
                self.announce(f"compiled decision contract -> {path}", level=2)


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    include_package_data=True,
    package_data={"": ["*.json", "*.vy", "*.yaml", "*.md"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    cmdclass={"build_py": build_py},
    maintainer="PoI Swarm developers",
    maintainer_email="dev@poi-swarm.invalid",
    description=("Per-robot py-evm chains, consensus engines (PoI, PoW, Clique-style PoA), "
                 "the decision contract and gossip."),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [

        ],
    },
)
