"""Experiments without hardware: record, replay and report a run of the headchair graph.

The pure cores below import no rclpy; the node modules (record_node, replay_node, status_node)
are the thin ROS wiring and are imported only by their console scripts.
"""
from .bagwriter import BagRecorder, RecorderStats
from .errors import ExperimentError
from .replay import BagTopic, ReplayItem, ReplaySource, header_stamp_ns, shift_header_stamp
from .series import Experiment, TopicSeries, load_experiment
from .summary import Latency, SafetyStop, latency, safety_stops, summary_markdown, time_in
from .typestore import build_typestore, ensure_type

__all__ = [
    'BagRecorder', 'BagTopic', 'Experiment', 'ExperimentError', 'Latency', 'RecorderStats',
    'ReplayItem', 'ReplaySource', 'SafetyStop', 'TopicSeries', 'build_typestore', 'ensure_type',
    'header_stamp_ns', 'latency', 'load_experiment', 'safety_stops', 'shift_header_stamp',
    'summary_markdown', 'time_in',
]
