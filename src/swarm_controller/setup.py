from setuptools import find_packages, setup

PACKAGE = "swarm_controller"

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
    description="Swarm controller service node: enrollment, certificates, revocation.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            'controller = swarm_controller.controller_node:main',
            'enroll = swarm_controller.enroll_cli:main'
        ],
    },
)
