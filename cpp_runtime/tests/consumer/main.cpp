// consumer: one planner step from a project outside fabgen (see CMakeLists.txt next to this file).
//
// At the middle of the joint ranges, at rest, with the goal 10 cm along x from the end effector and no
// obstacle, it prints the status and qddot (17 significant digits) on one line, and exits 0 when the step is
// ok. tests/test_cpp_runtime.py compares the numbers with the Python wrapper's on the same inputs.
#include <fabgen/planner.hpp>

#include FABGEN_PLANNER_TRAITS_HEADER

#include <cmath>
#include <cstdio>

int main() {
    using Traits = FABGEN_PLANNER_TRAITS;
    using PlannerT = fabgen::Planner<Traits>;
    const PlannerT planner;
    PlannerT::Joints q{}, qdot{};
    for (std::size_t i = 0; i < q.size(); ++i) {
        const double lo = Traits::q_min[i], hi = Traits::q_max[i];
        q[i] = std::isfinite(lo) && std::isfinite(hi) ? 0.5 * (lo + hi) : 0.0;
    }
    PlannerT::Goal goal = planner.forward_kinematics(q);
    goal[0] += 0.1;
    const PlannerT::Result r = planner.step(q, qdot, goal);
    std::printf("status %d qddot", static_cast<int>(r.status));
    for (double a : r.qddot) std::printf(" %.17g", a);
    std::printf("\n");
    return r.ok() ? 0 : 1;
}
