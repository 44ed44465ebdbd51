# The exposure time a camera reported for the colour image of the same stamp (a V4L2 control),
# written by relume's rosbag_recorder and read by its rosbag_replay.
std_msgs/Header header
float64 exposure_s
