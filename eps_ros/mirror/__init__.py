"""The Rerun mirror of both nodes: what they publish, laid out to be looked at.

Only this package imports rerun, and it never imports rclpy: the nodes hand it
plain numbers (sim time in seconds, the published vectors, the description
document) and it writes them to one recording per simulator run.
"""
