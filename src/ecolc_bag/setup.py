from setuptools import find_packages, setup

PACKAGE = "ecolc_bag"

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
    description="MCAP (rosbag2-compatible) recorder and replay executables of ecolc.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "record = ecolc_bag.recorder_node:main",
            "replay = ecolc_bag.replay_node:main",
            "inspect = ecolc_bag.inspect:main",
            "recover = ecolc_bag.recover:main",
        ],
    },
)
