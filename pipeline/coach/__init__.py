"""The coach: feature sequences, DTW comparison with templates, recognition and cues."""
