"""The wire protocol between the rig and a board (``docs/protocol.md``).

``framing``: COBS + CRC-16 packets; ``messages``: the payload of each message type;
``transport``: byte pipes (pyserial, python-can); ``client``: the rig's side of a
link; ``board``: a board's side, serving any ``Firmware``.
"""
