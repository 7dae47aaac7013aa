# The daemon pipeline: sources, queues, recording, storage.
#   store   the SQLite store every part of AVE writes to and reads from
add_subdirectory(store)
#   synthetic  a simulated phone session (simulator, PoseEstimator, synthetic camera) into the store
add_subdirectory(synthetic)
