"""The sizes of a calibration: the least a participant's fit needs, and the bootstrap's replicates.

Apart from :mod:`study.calibration.fit`, which loads scipy, pandas and the replay, so that
``study calibrate --help`` states them without loading any of those.
"""

#: The least a fit needs, per participant.
MIN_CORRECTIONS = 50
MIN_EPISODES = 3
#: Bootstrap replicates of the intervals.
BOOTSTRAP = 200
