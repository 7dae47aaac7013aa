# ave_fusion_clock
