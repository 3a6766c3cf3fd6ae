"""rosbag2 (Jazzy) compatible MCAP bags of the bench, without rclpy.

:mod:`.schemas` builds the ``ros2msg`` schemas and type hashes,
:mod:`.writer` writes a bag directory (``<name>_0.mcap`` + ``metadata.yaml``),
:mod:`.reader` reads messages, channel vectors and metadata back,
:mod:`.stream` is the fast streaming MCAP scan under the reader and the tools.
"""

from hyst_recorder.bag.reader import (BagMessage, ChannelVectors, RawMessage, iter_raw_messages,
                                     read_channel_vector_topics, read_channel_vectors,
                                     read_messages, read_metadata)
from hyst_recorder.bag.schemas import message_definition, type_hash
from hyst_recorder.bag.writer import BagWriter, TopicInfo, qos_dict, qos_yaml

__all__ = ["BagMessage", "BagWriter", "ChannelVectors", "RawMessage", "TopicInfo",
           "iter_raw_messages", "message_definition",
           "qos_dict", "qos_yaml", "read_channel_vector_topics", "read_channel_vectors", "read_messages", "read_metadata",
           "type_hash"]
