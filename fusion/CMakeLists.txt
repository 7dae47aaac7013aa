# Estimation, one library per job:
#   clock        device -> host clock models (offset and drift), robust to delivery jitter
#   orientation  error-state Kalman filter for attitude and gyro bias (gyro, accel, mag)
#   navigation   loosely coupled GNSS/INS position and velocity, RTS smoother, frame poses
#   sim          sensor simulator with ground truth (`ave sim`)
add_subdirectory(clock)
add_subdirectory(orientation)
add_subdirectory(navigation)
add_subdirectory(sim)
