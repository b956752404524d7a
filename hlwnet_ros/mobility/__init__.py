"""UE mobility in the room: random waypoint, Gauss-Markov and random walk (MODEL.md §5).

Every model is vectorised over UEs, owns its ``np.random.Generator`` and advances in steps
of ``scenario.step_s`` (10 ms); see :mod:`hlwnet_ros.mobility.base` for what positions and
velocities mean between steps.
"""

from hlwnet_ros.mobility.base import MobilityModel
from hlwnet_ros.mobility.factory import MOBILITY_MODELS, make_mobility
from hlwnet_ros.mobility.gauss_markov import GaussMarkov
from hlwnet_ros.mobility.random_walk import RandomWalk
from hlwnet_ros.mobility.random_waypoint import RandomWaypoint
from hlwnet_ros.mobility.speeds import draw_speeds, speed_grid, validate_mean_speed

__all__ = ['MOBILITY_MODELS', 'GaussMarkov', 'MobilityModel', 'RandomWalk', 'RandomWaypoint',
           'draw_speeds', 'make_mobility', 'speed_grid', 'validate_mean_speed']
