# ave_fusion_navigation
