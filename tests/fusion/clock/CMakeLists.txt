# tests for ave_fusion_clock
