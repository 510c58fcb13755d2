from setuptools import find_packages, setup

PACKAGE = "ecolc_system"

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
    description="Runs the ecolc node graph in one process (demo, tests, evaluation) on an isolated DDS domain.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)
