"""The two floor colours, which are also the two opinions a robot can hold.

Their values are the constants of the GroundColour interface (msg/msg/GroundColour.msg), the
one definition the simulator, the robots, the recorded messages and the viewers share.
"""
from poi_interfaces.msg import GroundColour

WHITE: int = GroundColour.WHITE
BLACK: int = GroundColour.BLACK
