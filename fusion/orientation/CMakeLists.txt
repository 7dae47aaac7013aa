# ave_fusion_orientation
