// Tests of the C++ wrapper and of the C library it wraps, run by ctest: status codes, exceptions, the world
// (moving obstacles, planes, boxes, the goal's motion) passed through fabgen::World as the C API gets it,
// parameters by name, the velocity command (qdot + dt qddot, clipped to the limits) and the coordinates'
// velocity of a differential drive, and 8 threads calling one planner giving exactly the serial results.
#include <fabgen/planner.hpp>

#include FABGEN_PLANNER_TRAITS_HEADER

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string_view>
#include <thread>
#include <vector>

namespace {

using PlannerT = fabgen::Planner<FABGEN_PLANNER_TRAITS>;
using T = FABGEN_PLANNER_TRAITS;
using Velocities = PlannerT::Velocities;
/// a mobile base: q starts with its planar pose x, y, yaw
const bool kMobile = std::string_view(T::base_type) != "fixed";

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

// dq/dt of planner.coordinate_velocity: J_nh(q) u on a differential drive (the base's world velocity written out,
// then the arm's velocities), qdot itself otherwise
template <class Traits, class P>
bool coordinate_velocity_is_j_nh_u(const P& planner, const typename P::Joints& q, const typename P::Velocities& u) {
    const typename P::Joints dq = planner.coordinate_velocity(q, u);
    if constexpr (Traits::diff_drive) {
        const double l = Traits::reference_offset, c = std::cos(q[2]), s = std::sin(q[2]);
        bool same = std::fabs(dq[0] - (u[0] * c - l * u[1] * s)) < 1e-12 &&
                    std::fabs(dq[1] - (u[0] * s + l * u[1] * c)) < 1e-12 && dq[2] == u[1];
        for (int i = 3; i < P::dof; ++i) same = same && dq[i] == u[i - 1];
        return same;
    } else {
        return dq == u;
    }
}

}  // namespace

int main() {
    const PlannerT planner;
    const PlannerT::Joints q = state(0);
    const Velocities qdot{};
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

    // too many planes or boxes -> bad argument, qddot 0
    std::vector<fabgen::Plane> planes(static_cast<std::size_t>(PlannerT::max_planes) + 1, {0, 0, 1, -1});
    std::vector<fabgen::Box> boxes(static_cast<std::size_t>(PlannerT::max_boxes) + 1, {0, 0, -5, 0.1, 0.1, 0.1, 0});
    fabgen::World crowded;
    crowded.set_planes(planes);
    r = planner.step(q, qdot, goal, crowded);
    check(r.status == fabgen::Status::bad_argument && r.qddot == Velocities{},
          "n_planes > max_planes -> bad_argument");
    crowded = fabgen::World{};
    crowded.set_boxes(boxes);
    check(planner.step(q, qdot, goal, crowded).status == fabgen::Status::bad_argument,
          "n_boxes > max_boxes -> bad_argument");
    threw = false;
    try {
        planner.compute(q, qdot, goal, crowded);
    } catch (const fabgen::PlannerError& e) {
        threw = e.status() == fabgen::Status::bad_argument;
    }
    check(threw, "compute(world) throws PlannerError(bad_argument)");

    // the world reaches the C API as it is: the wrapper's step equals the C call on the same arrays
    {
        const std::vector<fabgen::Obstacle> moving{{0.4, 0.2, 0.5, 0.08, 0.0, -0.2, 0.05, 0.0, 0.5, 0.0}};
        const std::vector<fabgen::Plane> floor{{0.0, 0.1, 1.0, -0.2}};
        const std::vector<fabgen::Box> shelf{{0.5, -0.3, 0.3, 0.1, 0.2, 0.02, 0.4}};
        fabgen::World world;
        world.goal_velocity = {0.05, -0.02, 0.0};
        world.goal_acceleration = {0.0, 0.1, 0.0};
        if (PlannerT::max_obstacles > 0) world.set_obstacles(moving);
        if (PlannerT::max_planes > 0) world.set_planes(floor);
        if (PlannerT::max_boxes > 0) world.set_boxes(shelf);
        Velocities qd{};
        for (int i = 0; i < PlannerT::n_velocity; ++i) qd[i] = 0.2 * std::sin(1.0 + i);
        const PlannerT::Result wrapped = planner.step(q, qd, goal, world);
        T::world_type c_world{};
        c_world.goal_velocity = world.goal_velocity.data();
        c_world.goal_acceleration = world.goal_acceleration.data();
        c_world.obstacles = reinterpret_cast<const double*>(world.obstacles);
        c_world.n_obstacles = static_cast<int>(world.n_obstacles);
        c_world.planes = reinterpret_cast<const double*>(world.planes);
        c_world.n_planes = static_cast<int>(world.n_planes);
        c_world.boxes = reinterpret_cast<const double*>(world.boxes);
        c_world.n_boxes = static_cast<int>(world.n_boxes);
        Velocities direct{};
        const int s = T::compute(q.data(), qd.data(), goal.data(), &c_world, T::manual_params.data(), direct.data());
        check(s == static_cast<int>(wrapped.status) && direct == wrapped.qddot, "step(world) is the C compute");
        // the goal's motion and a moving obstacle change the step; a World of nothing is the plain step
        check(planner.step(q, qd, goal, fabgen::World{}).qddot == planner.step(q, qd, goal).qddot,
              "an empty World is the plain step");
        fabgen::World still = world;
        still.goal_velocity = {};
        still.goal_acceleration = {};
        check(planner.step(q, qd, goal, still).qddot != wrapped.qddot, "the goal's motion changes qddot");
    }

    if (PlannerT::max_planes > 0) {
        // a plane above the robot (free side z >= 10) -> contact, qddot finite
        const std::vector<fabgen::Plane> above{{0.0, 0.0, 1.0, 10.0}};
        fabgen::World world;
        world.set_planes(above);
        r = planner.step(q, qdot, goal, world);
        check(r.status == fabgen::Status::contact && r.diagnostics.contact, "plane above the robot -> contact");
    }
    if (PlannerT::max_boxes > 0) {
        // around the base (a mobile base's pose)
        const std::vector<fabgen::Box> around{{kMobile ? q[0] : 0.0, kMobile ? q[1] : 0.0, 0.0, 3.0, 3.0, 3.0, 0.3}};
        fabgen::World world;
        world.set_boxes(around);
        r = planner.step(q, qdot, goal, world);
        check(r.status == fabgen::Status::contact && r.diagnostics.contact, "box around the robot -> contact");
    }

    if (PlannerT::max_obstacles > 0) {
        // an obstacle centred on the end effector's collision sphere -> contact, qddot still filled and finite
        const std::vector<fabgen::Obstacle> hit{{goal[0], goal[1], goal[2], 0.1}};
        const PlannerT::Joints at_goal = state(1);
        r = planner.step(at_goal, qdot, goal, hit);
        check(r.status == fabgen::Status::contact && r.diagnostics.contact, "penetration -> contact");
        finite = true;
        for (double v : r.qddot) finite = finite && std::isfinite(v);
        check(finite, "qddot in contact is finite");
        // at rest, a sphere moving towards the hand pushes it away; the same sphere at rest barely does
        const std::vector<fabgen::Obstacle> near{{goal[0], goal[1], goal[2] - 0.3, 0.05}};
        std::vector<fabgen::Obstacle> approaching = near;
        approaching[0].vz = 0.3;
        const Velocities at_rest = planner.step(at_goal, qdot, goal, near).qddot;
        const Velocities pushed = planner.step(at_goal, qdot, goal, approaching).qddot;
        double change = 0;
        for (int i = 0; i < PlannerT::n_velocity; ++i) change = std::max(change, std::fabs(pushed[i] - at_rest[i]));
        check(change > 1e-3, "a moving obstacle changes qddot of a robot at rest");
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

    // the velocity command: qdot + dt qddot inside the limits, clipped at them outside, bad dt refused
    {
        Velocities u{}, a{};
        for (int i = 0; i < PlannerT::n_velocity; ++i) {
            const double limit = std::isfinite(T::velocity_limits[i]) ? T::velocity_limits[i] : 1.0;
            u[i] = 0.5 * limit * std::sin(0.3 + i);
            a[i] = std::cos(0.7 * i);
        }
        const double dt = 0.01;
        PlannerT::Command c = PlannerT::velocity_command(u, a, dt);
        bool exact = c.ok() && c.clipped == 0;
        for (int i = 0; i < PlannerT::n_velocity; ++i) exact = exact && c.command[i] == u[i] + dt * a[i];
        check(exact, "velocity_command inside the limits is qdot + dt qddot");
        for (int i = 0; i < PlannerT::n_velocity; ++i) a[i] = (i % 2 ? -1.0 : 1.0) * 1e3;
        c = PlannerT::velocity_command(u, a, 1.0);
        bool clipped = c.ok();
        int n_limited = 0;
        for (int i = 0; i < PlannerT::n_velocity; ++i) {
            if (!std::isfinite(T::velocity_limits[i])) continue;
            ++n_limited;
            clipped = clipped && c.command[i] == (i % 2 ? -1.0 : 1.0) * T::velocity_limits[i];
        }
        check(clipped && c.clipped == n_limited, "velocity_command clips at the limits and counts the clipped entries");
        c = PlannerT::velocity_command(u, a, 0.0);
        check(c.status == fabgen::Status::bad_argument && c.command == Velocities{}, "velocity_command with dt = 0");
        c = PlannerT::velocity_command(u, a, std::numeric_limits<double>::quiet_NaN());
        check(c.status == fabgen::Status::bad_argument, "velocity_command with dt = NaN");
        check(coordinate_velocity_is_j_nh_u<T>(planner, q, u),
              "coordinate_velocity is J_nh(q) qdot (qdot itself without a differential drive)");
    }

    // 8 threads on one planner: exactly the serial results
    const int n_states = 400, n_threads = 8;
    std::vector<Velocities> serial(n_states), parallel(n_states);
    std::vector<fabgen::Obstacle> obstacles{{0.4, 0.1, 0.5, 0.08}};
    if (PlannerT::max_obstacles == 0) obstacles.clear();
    for (int k = 0; k < n_states; ++k) {
        Velocities qd{};
        for (int i = 0; i < PlannerT::n_velocity; ++i) qd[i] = 0.3 * std::cos(0.37 * k + i);
        serial[k] = planner.step(state(k + 2), qd, goal, obstacles).qddot;
    }
    std::vector<std::thread> threads;
    for (int t = 0; t < n_threads; ++t) {
        threads.emplace_back([&, t] {
            for (int rep = 0; rep < 5; ++rep) {
                for (int k = t; k < n_states; k += n_threads) {
                    Velocities qd{};
                    for (int i = 0; i < PlannerT::n_velocity; ++i) qd[i] = 0.3 * std::cos(0.37 * k + i);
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
