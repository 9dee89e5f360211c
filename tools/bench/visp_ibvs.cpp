// The 4-point IBVS step in ViSP C++, for tools/bench/servo_bench.py (the peer it
// measures side by side).  Compiled on the fly by the bench when libvisp-dev and a C++
// compiler are present:
//
//   c++ -O2 tools/bench/visp_ibvs.cpp $(pkg-config --cflags --libs visp) -o visp_ibvs
//
// Reads from stdin: runs steps lambda, wMc (3x4, row-major), the 4 points (world, x y z
// each), the desired normalised image points (x y each).  One step = what the Python
// step does: project the points at the current pose (vpPoint::track), build the
// features with their depth (vpFeatureBuilder), vpServo::computeControlLaw (eye-in-hand,
// current interaction matrix, constant gain) and move the camera by the exponential map
// (cMw <- exp(v)^-1 cMw, as vpSimulatorCamera).  Prints one JSON object: the median
// time per step (us, CPU time of the process), the steps until the pixel error (f = 800)
// is below 0.5 px and the final camera position (world frame).
#include <visp3/core/vpExponentialMap.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpPoint.h>
#include <visp3/visual_features/vpFeatureBuilder.h>
#include <visp3/visual_features/vpFeaturePoint.h>
#include <visp3/vs/vpServo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <vector>

static double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main() {
  int runs = 0, steps = 0;
  double lambda = 0.0;
  if (!(std::cin >> runs >> steps >> lambda) || runs < 1 || steps < 1) {
    std::cerr << "visp_ibvs: expected runs steps lambda on stdin\n";
    return 2;
  }
  vpHomogeneousMatrix wMc0;
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 4; j++) std::cin >> wMc0[i][j];
  double P[4][3], sd[4][2];
  for (auto &p : P) std::cin >> p[0] >> p[1] >> p[2];
  for (auto &d : sd) std::cin >> d[0] >> d[1];
  if (!std::cin) {
    std::cerr << "visp_ibvs: bad input\n";
    return 2;
  }

  std::vector<double> times;
  times.reserve(static_cast<size_t>(runs) * steps);
  int first_below = -1;
  vpHomogeneousMatrix wMc;
  for (int run = 0; run < runs; run++) {
    vpPoint point[4];
    vpFeaturePoint p[4], pd[4];
    vpServo task;
    task.setServo(vpServo::EYEINHAND_CAMERA);
    task.setInteractionMatrixType(vpServo::CURRENT);
    task.setLambda(lambda);
    vpHomogeneousMatrix cMw = wMc0.inverse();
    for (int i = 0; i < 4; i++) {
      point[i].setWorldCoordinates(P[i][0], P[i][1], P[i][2]);
      point[i].track(cMw);
      vpFeatureBuilder::create(p[i], point[i]);
      pd[i].buildFrom(sd[i][0], sd[i][1], 1.0);  // Z* unused with CURRENT
      task.addFeature(p[i], pd[i]);
    }
    for (int k = 0; k < steps; k++) {
      double t0 = cpu_now();
      for (int i = 0; i < 4; i++) {
        point[i].track(cMw);
        vpFeatureBuilder::create(p[i], point[i]);
      }
      vpColVector v = task.computeControlLaw();
      cMw = vpExponentialMap::direct(v, 1.0).inverse() * cMw;
      times.push_back(cpu_now() - t0);
      if (run == 0 && first_below < 0) {
        double e = 800.0 * std::sqrt(task.getError().sumSquare());
        if (e < 0.5) first_below = k;
      }
    }
    wMc = cMw.inverse();
  }
  std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
  double med = times[times.size() / 2];
  std::printf(
      "{\"us_per_step\": %.4f, \"steps_to_0.5px\": %d, \"final_camera_position\": [%.12g, %.12g, "
      "%.12g], \"visp_version\": \"%d.%d.%d\"}\n",
      1e6 * med, first_below, wMc[0][3], wMc[1][3], wMc[2][3], VISP_VERSION_MAJOR,
      VISP_VERSION_MINOR, VISP_VERSION_PATCH);
  return 0;
}
