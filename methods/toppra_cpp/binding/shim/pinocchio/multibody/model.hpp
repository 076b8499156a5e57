// toppra 0.6.8's joint_torque/pinocchio.hpp includes Pinocchio 2/3's per-part headers; Pinocchio 4
// (the pin wheel) has one header for the multibody part, with the same Model and Data.
#pragma once
#include <pinocchio/multibody.hpp>
