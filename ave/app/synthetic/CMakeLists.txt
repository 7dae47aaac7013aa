# ave_app_synthetic: a simulated phone session written to the store, its photos rendered by the
# synthetic camera (GL) from the true poses; and the photo maker `ave log synth` hands to the
# GL-free simulated phone of ingest/synthetic.
ave_library(ave_app_synthetic
  SOURCES src/synthetic_session.cpp
  PUBLIC_DEPS ave_world_model ave_world_camera ave_fusion_sim ave_base_geo ave_base_core Eigen3::Eigen
  PRIVATE_DEPS ave_ingest_store ave_app_render ave_fusion_navigation ave_dep_opencv nlohmann_json::nlohmann_json fmt::fmt
               spdlog::spdlog)
