"""The device side: a virtual Dynamixel chain speaking Protocol 2.0 byte for byte.

Kept apart from the host side (``sim2real.hal``); shares only the control-table
data in ``sim2real.servos``.
"""
