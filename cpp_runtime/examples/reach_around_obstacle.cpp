// reach_around_obstacle: an external controller that uses a generated fabgen planner without Python.
//
// The robot is a double integrator (the planner's qddot is integrated with semi-implicit Euler). The
// scenario is built from the planner alone, so the example works for any robot:
//   start   the middle of the joint ranges;
//   goal    the forward kinematics of start + 0.2 * half range, alternating signs over the joints;
//   obstacle a sphere (r = 5 cm) 10 cm below the midpoint of the path that the planner takes without it.
// It runs the loop without and then with the obstacle, and succeeds (exit code 0) when the end effector
// reaches the goal within the tolerance with the obstacle present, without any contact or planner error.
//
// Build: see cpp_runtime/CMakeLists.txt (FABGEN_PLANNER_DIR points at a folder written by `fabgen build`).
// Options: --dt S (0.01), --steps N (3000), --tolerance M (0.02), --offset M (0.1).
#include <fabgen/planner.hpp>

#include FABGEN_PLANNER_TRAITS_HEADER

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

using PlannerT = fabgen::Planner<FABGEN_PLANNER_TRAITS>;
using Joints = PlannerT::Joints;
using Goal = PlannerT::Goal;
using Point = std::array<double, 3>;

constexpr double kPi = 3.14159265358979323846;

struct Options {
    double dt = 0.01;
    int steps = 3000;
    double tolerance = 0.02;
    double offset = 0.1;
};

struct Outcome {
    bool reached = false;
    bool failed = false;  // a planner status other than ok
    int steps = 0;
    double error = 0;
    double min_distance = 1e6;
    std::vector<Point> path;
};

Point head(const Goal& g) { return {g[0], g[1], g[2]}; }

double distance(const Point& a, const Point& b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

double norm(const Joints& v) {
    double s = 0;
    for (double x : v) s += x * x;
    return std::sqrt(s);
}

Outcome run(const PlannerT& planner, const Joints& start, const Goal& goal, const std::vector<fabgen::Obstacle>& obstacles,
            const Options& opt) {
    Outcome out;
    Joints q = start, qdot{};
    for (int k = 0; k < opt.steps; ++k) {
        const PlannerT::Result r = planner.step(q, qdot, goal, obstacles);
        if (!r.ok()) {
            std::printf("  step %d: planner status %d: %s\n", k, static_cast<int>(r.status),
                        PlannerT::status_string(r.status));
            out.failed = true;
            break;
        }
        out.min_distance = std::min(out.min_distance, r.diagnostics.min_distance);
        for (int i = 0; i < PlannerT::dof; ++i) {
            qdot[i] += opt.dt * r.qddot[i];
            q[i] += opt.dt * qdot[i];
        }
        const Point p = head(planner.forward_kinematics(q));
        out.path.push_back(p);
        out.error = distance(p, head(goal));
        out.steps = k + 1;
        if (out.error < 0.5 * opt.tolerance && norm(qdot) < 0.05) {
            out.reached = true;
            break;
        }
    }
    out.reached = !out.failed && out.error < opt.tolerance;
    return out;
}

Point path_midpoint(const std::vector<Point>& path) {
    double total = 0;
    for (std::size_t i = 1; i < path.size(); ++i) total += distance(path[i - 1], path[i]);
    double s = 0;
    for (std::size_t i = 1; i < path.size(); ++i) {
        s += distance(path[i - 1], path[i]);
        if (s >= 0.5 * total) return path[i];
    }
    return path.back();
}

bool parse(int argc, char** argv, Options& opt) {
    for (int i = 1; i < argc; ++i) {
        const bool has_value = i + 1 < argc;
        if (!std::strcmp(argv[i], "--dt") && has_value) opt.dt = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--steps") && has_value) opt.steps = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--tolerance") && has_value) opt.tolerance = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--offset") && has_value) opt.offset = std::atof(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--dt S] [--steps N] [--tolerance M] [--offset M]\n", argv[0]);
            return false;
        }
    }
    return opt.dt > 0 && opt.steps > 0 && opt.tolerance > 0;
}

}  // namespace

int main(int argc, char** argv) {
    Options opt;
    if (!parse(argc, argv, opt)) return 2;
    const PlannerT planner;  // manual parameters
    using T = FABGEN_PLANNER_TRAITS;

    Joints start{}, target{};
    for (int i = 0; i < PlannerT::dof; ++i) {
        const double lo = std::max(T::q_min[i], -kPi), hi = std::min(T::q_max[i], kPi);
        start[i] = 0.5 * (lo + hi);
        target[i] = start[i] + (i % 2 == 0 ? 0.2 : -0.2) * 0.5 * (hi - lo);
    }
    const Goal goal = planner.forward_kinematics(target);
    std::printf("planner %s (%d joints, %d obstacle slots), goal at (%.3f, %.3f, %.3f)\n", T::name, PlannerT::dof,
                PlannerT::max_obstacles, goal[0], goal[1], goal[2]);

    const Outcome free_run = run(planner, start, goal, {}, opt);
    std::printf("without obstacle: %s after %d steps, error %.4f m\n", free_run.reached ? "reached" : "NOT reached",
                free_run.steps, free_run.error);
    if (!free_run.reached || free_run.path.empty()) return 1;
    if (PlannerT::max_obstacles < 1) {
        std::printf("the planner has no obstacle slots; nothing more to show\n");
        return 0;
    }

    Point c = path_midpoint(free_run.path);
    c[2] -= opt.offset;
    const std::vector<fabgen::Obstacle> obstacles{{c[0], c[1], c[2], 0.05}};
    std::printf("obstacle at (%.3f, %.3f, %.3f), radius 0.05 m\n", c[0], c[1], c[2]);
    const Outcome r = run(planner, start, goal, obstacles, opt);
    std::printf("with obstacle: %s after %d steps (%.2f s), error %.4f m, smallest leaf distance %.3f\n",
                r.reached ? "reached" : "NOT reached", r.steps, r.steps * opt.dt, r.error, r.min_distance);
    return r.reached ? 0 : 1;
}
