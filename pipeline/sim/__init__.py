"""A person training in front of a virtual Kinect v2, with ground truth."""
