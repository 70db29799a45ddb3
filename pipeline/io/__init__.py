"""Skeleton files in and out: Kinefit's JSON/CSV/NPZ and the real datasets' formats."""

from pipeline.io.formats import check_readable as check_readable
from pipeline.io.formats import detect_format as detect_format
from pipeline.io.formats import read_recording as read_recording
from pipeline.io.formats import read_sequence as read_sequence
from pipeline.io.formats import read_sequence_and_format as read_sequence_and_format
from pipeline.io.formats import write_sequence as write_sequence
from pipeline.io.json_sequence import sequence_from_dict as sequence_from_dict
from pipeline.io.json_sequence import sequence_to_dict as sequence_to_dict
from pipeline.io.recording import Recording as Recording
from pipeline.io.recording import write_recording as write_recording
