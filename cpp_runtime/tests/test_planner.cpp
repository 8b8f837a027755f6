// Tests of the C++ wrapper and of the C library it wraps, run by ctest: status codes, exceptions, parameters
// by name, and 8 threads calling one planner giving exactly the serial results.
#include <fabgen/planner.hpp>

#include FABGEN_PLANNER_TRAITS_HEADER

#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>
#include <vector>

namespace {

using PlannerT = fabgen::Planner<FABGEN_PLANNER_TRAITS>;
using T = FABGEN_PLANNER_TRAITS;

int failures = 0;

void check(bool ok, const char* what) {
    if (!ok) {
        std::printf("FAILED: %s\n", what);
        ++failures;
    }
}

PlannerT::Joints state(int k) {
    PlannerT::Joints q{};
    for (int i = 0; i < PlannerT::dof; ++i) {
        const double lo = std::max(T::q_min[i], -3.0), hi = std::min(T::q_max[i], 3.0);
        q[i] = lo + (hi - lo) * (0.5 + 0.4 * std::sin(0.7 * k + 1.3 * i));
    }
    return q;
}

}  // namespace

int main() {
    const PlannerT planner;
    const PlannerT::Joints q = state(0), qdot{};
    const PlannerT::Goal goal = planner.forward_kinematics(state(1));

    // success
    PlannerT::Result r = planner.step(q, qdot, goal);
    check(r.ok(), "a plain step returns ok");
    bool finite = true;
    for (double v : r.qddot) finite = finite && std::isfinite(v);
    check(finite, "qddot is finite");

    // non-finite input -> status and exception
    PlannerT::Joints bad = q;
    bad[0] = std::numeric_limits<double>::quiet_NaN();
    check(planner.step(bad, qdot, goal).status == fabgen::Status::nonfinite_input, "NaN in q -> nonfinite_input");
    bool threw = false;
    try {
        planner.compute(bad, qdot, goal);
    } catch (const fabgen::PlannerError& e) {
        threw = e.status() == fabgen::Status::nonfinite_input;
    }
    check(threw, "compute() throws PlannerError(nonfinite_input)");

    // too many obstacles -> bad argument
    std::vector<fabgen::Obstacle> many(static_cast<std::size_t>(PlannerT::max_obstacles) + 1, {0, 0, 5, 0.1});
    check(planner.step(q, qdot, goal, many).status == fabgen::Status::bad_argument,
          "n_obstacles > max_obstacles -> bad_argument");

    if (PlannerT::max_obstacles > 0) {
        // an obstacle centred on the end effector's collision sphere -> contact, qddot still filled and finite
        const std::vector<fabgen::Obstacle> hit{{goal[0], goal[1], goal[2], 0.1}};
        const PlannerT::Joints at_goal = state(1);
        r = planner.step(at_goal, qdot, goal, hit);
        check(r.status == fabgen::Status::contact && r.diagnostics.contact, "penetration -> contact");
        finite = true;
        for (double v : r.qddot) finite = finite && std::isfinite(v);
        check(finite, "qddot in contact is finite");
    }

    // parameters by name
    PlannerT tuned;
    tuned.set_param("B_max", 10.0);
    check(tuned.params()[T::param_index("B_max")] == 10.0, "set_param by name");
    threw = false;
    try {
        tuned.set_param("no_such_parameter", 1.0);
    } catch (const std::invalid_argument&) {
        threw = true;
    }
    check(threw, "an unknown parameter name throws");

    // 8 threads on one planner: exactly the serial results
    const int n_states = 400, n_threads = 8;
    std::vector<PlannerT::Joints> serial(n_states), parallel(n_states);
    std::vector<fabgen::Obstacle> obstacles{{0.4, 0.1, 0.5, 0.08}};
    if (PlannerT::max_obstacles == 0) obstacles.clear();
    for (int k = 0; k < n_states; ++k) {
        PlannerT::Joints qd{};
        for (int i = 0; i < PlannerT::dof; ++i) qd[i] = 0.3 * std::cos(0.37 * k + i);
        serial[k] = planner.step(state(k + 2), qd, goal, obstacles).qddot;
    }
    std::vector<std::thread> threads;
    for (int t = 0; t < n_threads; ++t) {
        threads.emplace_back([&, t] {
            for (int rep = 0; rep < 5; ++rep) {
                for (int k = t; k < n_states; k += n_threads) {
                    PlannerT::Joints qd{};
                    for (int i = 0; i < PlannerT::dof; ++i) qd[i] = 0.3 * std::cos(0.37 * k + i);
                    parallel[k] = planner.step(state(k + 2), qd, goal, obstacles).qddot;
                }
            }
        });
    }
    for (auto& th : threads) th.join();
    bool same = true;
    for (int k = 0; k < n_states; ++k) same = same && serial[k] == parallel[k];
    check(same, "8 threads give exactly the serial results");

    std::printf("%s: %d failure(s)\n", T::name, failures);
    return failures == 0 ? 0 : 1;
}
