from setuptools import find_packages, setup

PACKAGE = "sumo_bridge"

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
    description="SUMO (libsumo) bridge node of ecolc: scenario generation, V2V/SPaT/ego publication, acceleration commands, run summary.",
    license="Apache-2.0",
    entry_points={"console_scripts": ['bridge = sumo_bridge.node:main']},
)
