from setuptools import find_packages, setup

PACKAGE = "experiment_manager"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    include_package_data=True,
    package_data={"": ["*.json", "*.vy", "*.yaml", "*.md", "*.xml"], "experiment_manager.dashboard": ["static/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PoI Swarm developers",
    maintainer_email="dev@poi-swarm.invalid",
    description="Sweeps, consensus detection, results, rosbag recording, analysis, plots and the dashboard.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'sweep = experiment_manager.cli.sweep:main',
            'analyze = experiment_manager.cli.analyze:main',
            'replay = experiment_manager.cli.replay:main',
            'report = experiment_manager.cli.report:main',
            'dashboard = experiment_manager.dashboard.cli:main',
            'chain-rpc = experiment_manager.rpc.cli:main',
            'calibrate = experiment_manager.cli.calibrate:main'
        ],
    },
)
