"""Real rover logs in and out: ROS 1 bags, ROS 2 bags (sqlite3, MCAP), MCAP files, CSVs, the project's npz.

- :mod:`.sources`: the SOURCE syntax (``odom:/wheel/odom``, ``joints:/joint_states``,
  ``pose:/mocap/pose``...) and the conversions of each kind into a body-frame twist;
- :mod:`.frames`: quaternions, world-to-body rotation, poses differentiated and low-passed;
- :mod:`.resample`: streams on their own clocks aligned to the detector's rate, gaps and
  out-of-order stamps handled and counted;
- :mod:`.reader`: bags through ``rosbags`` (no ROS install), errors naming the file and topic;
- :mod:`.tables`: CSV columns, their units and the ``--column`` map;
- :mod:`.inputs`: any log as the detector's input;
- :mod:`.detect`: ``rover-rescue detect run``;
- :mod:`.writer`: simulated runs as bags in standard messages (``rover-rescue record --format``).

``rosbags`` is imported only when a bag is read or written (``pip install -e .[bags]``).
"""
