# ave_fusion_assignment: minimum-cost rectangular assignment (Hungarian, shortest augmenting paths) with
# forbidden pairs; used by the MOT metrics (per-frame and identity matching) and the trackers.
ave_library(ave_fusion_assignment
  SOURCES src/assignment.cpp
  PUBLIC_DEPS Eigen3::Eigen)
