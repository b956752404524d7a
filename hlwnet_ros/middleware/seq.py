"""Sequence numbering: the ``uint64 seq`` field of a message, filled by whoever sends it.

An extra of this project, not of ROS: messages and service halves of hlwnet_msgs that
have a ``seq`` field get 1, 2, ... per sender (a publisher, a client, a server), so
receivers and bags can count gaps. Both backends' publishers, clients and services use
:class:`SeqCounter`; node code never numbers by hand.
"""


def has_seq(msg_type) -> bool:
    """Whether ``msg_type`` has a scalar ``uint64 seq`` field.

    ``msg_type`` is a rosidl class or this package's CDR class (both have rclpy's
    ``get_fields_and_field_types()``).
    """
    return msg_type.get_fields_and_field_types().get('seq') == 'uint64'


class SeqCounter:
    """Numbers the messages of one sender.

    Args:
        msg_type: the message class; a class without ``seq`` is counted but not stamped.
    """

    __slots__ = ('seq', 'stamps')

    def __init__(self, msg_type):
        self.seq = 0
        """The number given to the last message (0 before the first)."""
        self.stamps = has_seq(msg_type)

    def stamp(self, msg):
        """Give ``msg`` the next number (when its type has ``seq``); returns ``msg``."""
        self.seq += 1
        if self.stamps:
            msg.seq = self.seq
        return msg
