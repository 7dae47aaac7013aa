// Development tool: runs the filter over BROAD trials and prints the errors (not a test).
#include "fusion/orientation/broad.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

int main(int argc, char** argv) {
  ave::fusion::orientation::OrientationFilterOptions o;
  int first = 1;
  bool smooth = false;
  if (argc > 1 && std::string(argv[1]) == "--smooth") {
    smooth = true;
    first = 2;
  }
  if (argc > first + 1 && std::string(argv[first]) == "--options") {
    std::ifstream in(argv[first + 1]);
    std::stringstream ss;
    ss << in.rdbuf();
    o = ave::fusion::orientation::OrientationFilterOptions::parse(ss.str(), argv[first + 1]);
    first += 2;
  }
  double sum[3] = {0, 0, 0}, sum_s[3] = {0, 0, 0};
  int n = 0;
  for (int i = first; i < argc; ++i) {
    const auto trial = ave::fusion::orientation::read_broad_csv(argv[i]);
    const auto run = ave::fusion::orientation::run_broad(trial, o, smooth);
    std::printf("%-45s %6.2f %6.2f %6.2f  acc_rej %llu mag_rej %llu refchg %llu\n", run.trial.c_str(), run.errors.total_rmse_deg,
                run.errors.heading_rmse_deg, run.errors.inclination_rmse_deg,
                static_cast<unsigned long long>(run.warnings.accel_rejected),
                static_cast<unsigned long long>(run.warnings.mag_rejected),
                static_cast<unsigned long long>(run.warnings.mag_reference_changes));
    if (run.smoothed_errors) {
      const auto& e = *run.smoothed_errors;
      std::printf("%-45s %6.2f %6.2f %6.2f  (RTS smoothed)\n", "", e.total_rmse_deg, e.heading_rmse_deg,
                  e.inclination_rmse_deg);
      sum_s[0] += e.total_rmse_deg;
      sum_s[1] += e.heading_rmse_deg;
      sum_s[2] += e.inclination_rmse_deg;
    }
    sum[0] += run.errors.total_rmse_deg;
    sum[1] += run.errors.heading_rmse_deg;
    sum[2] += run.errors.inclination_rmse_deg;
    ++n;
  }
  std::printf("%-45s %6.2f %6.2f %6.2f\n", "mean", sum[0] / n, sum[1] / n, sum[2] / n);
  if (smooth) std::printf("%-45s %6.2f %6.2f %6.2f\n", "mean (RTS smoothed)", sum_s[0] / n, sum_s[1] / n, sum_s[2] / n);
}
