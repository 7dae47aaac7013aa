# ave_fusion_sim
