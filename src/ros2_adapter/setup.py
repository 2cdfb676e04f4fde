from setuptools import find_packages, setup

PACKAGE = "ros2_adapter"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PoI Swarm developers",
    maintainer_email="dev@poi-swarm.invalid",
    description="The ros2 command (run, topic, service, interface, bag) for venvs without ros2cli.",
    license="Apache-2.0",
    # No setup.cfg moving scripts to lib/<package>: ``ros2`` is a command on PATH (bin/), not an
    # executable of ``ros2 run``.
    entry_points={
        "console_scripts": [
            'ros2 = ros2_adapter.main:main'
        ],
    },
)
