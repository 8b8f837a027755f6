// fabgen/world.hpp: the world a fabgen planner sees, for the header-only C++ wrapper (fabgen/planner.hpp).
//
// Generated from fabgen's world kinds (fabgen/world/, one module per kind) by
// `python scripts/generate_cpp_world.py`; do not edit (tests/test_cpp_runtime.py checks that it is current).
// Each struct is layout-compatible with one slot of its kind; fabgen::World views contiguous arrays of them.
#ifndef FABGEN_WORLD_HPP
#define FABGEN_WORLD_HPP

#include <array>
#include <cstddef>
#include <type_traits>

namespace fabgen {

using Vec3 = std::array<double, 3>;

/// A sphere obstacle: centre [m], radius [m] (radius <= 0 disables the slot), and the centre's velocity [m/s] and
/// acceleration [m/s^2]: {x, y, z, radius} is an obstacle at rest.
struct Obstacle {
    double x = 0, y = 0, z = 0, radius = 0, vx = 0, vy = 0, vz = 0, ax = 0, ay = 0, az = 0;
};
static_assert(sizeof(Obstacle) == 10 * sizeof(double) &&
                  std::is_standard_layout<Obstacle>::value,
              "fabgen::Obstacle must be layout-compatible with one obstacle slot of 10 doubles");

/// A half-space: the free side is n . p >= d (any non-zero length of n; a zero normal disables the slot).
struct Plane {
    double nx = 0, ny = 0, nz = 0, d = 0;
};
static_assert(sizeof(Plane) == 4 * sizeof(double) &&
                  std::is_standard_layout<Plane>::value,
              "fabgen::Plane must be layout-compatible with one plane slot of 4 doubles");

/// A box: centre [m], half extents [m] along its own axes (one <= 0 disables the slot), and the yaw [rad] of those
/// axes about the base z axis.
struct Box {
    double x = 0, y = 0, z = 0, hx = 0, hy = 0, hz = 0, yaw = 0;
};
static_assert(sizeof(Box) == 7 * sizeof(double) &&
                  std::is_standard_layout<Box>::value,
              "fabgen::Box must be layout-compatible with one box slot of 7 doubles");

/// A capsule: the end points a and b of its axis [m], its radius [m] (radius <= 0 disables the slot), and the
/// velocity [m/s] and acceleration [m/s^2] of the whole capsule: {ax, .., bz, radius} is one at rest.
struct Capsule {
    double ax = 0, ay = 0, az = 0, bx = 0, by = 0, bz = 0, radius = 0, vx = 0, vy = 0, vz = 0, wx = 0, wy = 0, wz = 0;
};
static_assert(sizeof(Capsule) == 13 * sizeof(double) &&
                  std::is_standard_layout<Capsule>::value,
              "fabgen::Capsule must be layout-compatible with one capsule slot of 13 doubles");

/// A distance field sampled at one collision sphere's centre: distance [m], gradient, rate [m/s], the Hessian's xx,
/// xy, xz, yy, yz, zz [1/m] and observed (<= 0: the slot is unused).
struct FieldSample {
    double distance = 0, grad_x = 0, grad_y = 0, grad_z = 0, rate = 0, hxx = 0, hxy = 0, hxz = 0, hyy = 0, hyz = 0, hzz = 0, observed = 0;
};
static_assert(sizeof(FieldSample) == 12 * sizeof(double) &&
                  std::is_standard_layout<FieldSample>::value,
              "fabgen::FieldSample must be layout-compatible with one sample slot of 12 doubles");

/// What the planner sees besides the robot and the goal: the goal's motion and views of contiguous arrays of
/// each world kind (not copied: they must outlive the calls that use the World). A default World is the goal
/// at rest in an empty world. A kind the planner was not built with must stay empty (Status::bad_argument).
struct World {
    Vec3 goal_velocity{};      ///< velocity of the goal position [m/s] (zero: at rest)
    Vec3 goal_acceleration{};  ///< acceleration of the goal position [m/s^2]
    const Obstacle* obstacles = nullptr;
    std::size_t n_obstacles = 0;
    const Plane* planes = nullptr;
    std::size_t n_planes = 0;
    const Box* boxes = nullptr;
    std::size_t n_boxes = 0;
    const Capsule* capsules = nullptr;
    std::size_t n_capsules = 0;
    const FieldSample* field = nullptr;
    std::size_t n_field = 0;

    /// View a contiguous container (std::array, std::vector, ...) of each kind. The container must outlive the
    /// World's use: a temporary (whose storage ends with the statement) is refused at compile time.
    template <class Container>
    World& set_obstacles(const Container& c) noexcept {
        obstacles = c.data();
        n_obstacles = c.size();
        return *this;
    }
    template <class Container>
    World& set_obstacles(const Container&& c) = delete;
    template <class Container>
    World& set_planes(const Container& c) noexcept {
        planes = c.data();
        n_planes = c.size();
        return *this;
    }
    template <class Container>
    World& set_planes(const Container&& c) = delete;
    template <class Container>
    World& set_boxes(const Container& c) noexcept {
        boxes = c.data();
        n_boxes = c.size();
        return *this;
    }
    template <class Container>
    World& set_boxes(const Container&& c) = delete;
    template <class Container>
    World& set_capsules(const Container& c) noexcept {
        capsules = c.data();
        n_capsules = c.size();
        return *this;
    }
    template <class Container>
    World& set_capsules(const Container&& c) = delete;
    template <class Container>
    World& set_field(const Container& c) noexcept {
        field = c.data();
        n_field = c.size();
        return *this;
    }
    template <class Container>
    World& set_field(const Container&& c) = delete;
};

}  // namespace fabgen

#endif  // FABGEN_WORLD_HPP
