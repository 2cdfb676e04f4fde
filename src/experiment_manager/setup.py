from setuptools import find_packages, setup

PACKAGE = "experiment_manager"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    include_package_data=True,
    package_data={"": ["*.json", "*.vy", "*.yaml", "*.md"], "experiment_manager.dashboard": ["static/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PoI Swarm developers",
    maintainer_email="dev@poi-swarm.invalid",
    description="Sweeps, consensus detection, results, rosbag recording, analysis, plots, and the ros2 CLI adapter.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'sweep = experiment_manager.sweep_cli:main',
            'analyze = experiment_manager.analyze_cli:main',
            'replay = experiment_manager.replay_cli:main',
            'report = experiment_manager.report_cli:main',
            'dashboard = experiment_manager.dashboard.cli:main',
            'ros2 = experiment_manager.ros2cli.main:main'
        ],
    },
)
