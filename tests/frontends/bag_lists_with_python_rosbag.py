#!/usr/bin/python3
"""Debian's python3-rosbag lists a bag written by `fmc-svil simulate --bag`.

usage: bag_lists_with_python_rosbag.py FMC_SVIL SOURCE_DIR WORK_DIR
"""
import os
import subprocess
import sys

import rosbag


def main():
    cli, source, work = sys.argv[1:4]
    out = os.path.join(work, "python_bag")
    subprocess.check_call([cli, "simulate", os.path.join(source, "configs/sim/zigzag_cloudy.yaml"), "--out", out,
                           "--duration", "0.2", "--bag", "--quiet"])
    info = rosbag.Bag(os.path.join(out, "flight.bag")).get_type_and_topic_info()
    expected = {"/cam0/image_raw": ("sensor_msgs/Image", 7), "/cam1/image_raw": ("sensor_msgs/Image", 7),
                "/imu0": ("sensor_msgs/Imu", 41), "/groundtruth": ("geometry_msgs/PoseStamped", 21)}
    failures = 0
    for topic, (msg_type, count) in expected.items():
        got = info.topics.get(topic)
        ok = got is not None and got.msg_type == msg_type and got.message_count == count
        print(("ok   " if ok else "FAIL ") + f"{topic}: {got.msg_type if got else None} x{got.message_count if got else 0}")
        failures += 0 if ok else 1
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
