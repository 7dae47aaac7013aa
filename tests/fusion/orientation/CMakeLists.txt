# tests for ave_fusion_orientation
