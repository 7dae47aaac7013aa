// Input sanity test of OrientationFilter; see sample_screen.hpp.
#include "sample_screen.hpp"

namespace ave::fusion::orientation::orientation_detail {

bool SampleScreen::accept(SensorKind kind, const Eigen::Vector3d& v, std::uint32_t stuck_max_repeats,
                          OrientationWarnings& warnings) {
  if (!v.allFinite()) {
    ++warnings.non_finite_samples;
    return false;
  }
  StuckTracker& st = stuck_[static_cast<std::size_t>(kind)];
  if ((v.array() == st.last.array()).all()) {
    ++st.repeats;
    if (st.repeats == stuck_max_repeats) ++warnings.stuck_sensor_runs;
    if (st.repeats >= stuck_max_repeats) {
      ++warnings.stuck_samples_dropped;
      return false;
    }
    // A magnetometer sampled slower than the IMU is delivered as repeated values; a repeat
    // carries no new information and would make the filter overconfident.
    if (kind == SensorKind::mag) return false;
  } else {
    st.repeats = 0;
    st.last = v;
  }
  return true;
}

} // namespace ave::fusion::orientation::orientation_detail
