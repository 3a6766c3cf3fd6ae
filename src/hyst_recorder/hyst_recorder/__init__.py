"""The bench's recorder node and its bag library (rosbag2 MCAP writer, readers, repair) with the bag tools: hyst_bag_info, hyst_replay."""
