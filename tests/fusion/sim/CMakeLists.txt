# tests for ave_fusion_sim
