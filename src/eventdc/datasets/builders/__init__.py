"""Builders that turn recordings into the eventdc layout: ``eventdc build {rosbag,semisyn,dsec}``."""

from __future__ import annotations


def add_parser(subparsers) -> None:
    """Register ``eventdc build`` and its sub-commands."""
    from eventdc.datasets.builders import dsec, rosbag, semisyn

    build = subparsers.add_parser("build")
    sub = build.add_subparsers(dest="build_command", required=True, metavar="SOURCE")
    rosbag.add_parser(sub)
    semisyn.add_parser(sub)
    dsec.add_parser(sub)
