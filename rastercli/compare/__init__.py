"""Golden-image comparison: metrics and thresholds (metrics), signed heat maps (maps), files
and folders of goldens with update (files), and a pytest helper (testing)."""

from rastercli.compare.files import EXIT_STATUS, CannotCompare, FileResult, FolderResult, \
    compare_files, compare_folders, read_image
from rastercli.compare.maps import heat_map
from rastercli.compare.metrics import FLIP_MISSING, PRESETS, Comparison, \
    ImageDifference, Thresholds, compare_images, difference, flip_available, flip_error, \
    mean_flip
from rastercli.compare.testing import assert_matches_golden

__all__ = ["EXIT_STATUS", "CannotCompare", "Comparison", "FLIP_MISSING",
           "FileResult", "FolderResult", "ImageDifference", "PRESETS", "Thresholds",
           "assert_matches_golden", "compare_files", "compare_folders", "compare_images",
           "difference", "flip_available", "flip_error", "heat_map", "mean_flip", "read_image"]
