from setuptools import find_packages, setup

PACKAGE = "arena_sim"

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
    maintainer="PoI Swarm developers",
    maintainer_email="dev@poi-swarm.invalid",
    description="pymunk arena: physics, ground tiles, proximity, range-filtered radio, simulated time.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'arena = arena_sim.arena_node:main'
        ],
    },
)
