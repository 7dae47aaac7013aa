# tests for ave_fusion_navigation
