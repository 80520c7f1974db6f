// The installed modalbrake::pinocchio: a two-link pendulum from URDF text, its mass
// matrix and gravity torque at rest, horizontal (g = m l_c per link, lumped here).
#include <cmath>
#include <cstdio>

#include "modalbrake/pinocchio/pinocchio_model.hpp"

static const char* kUrdf = R"(<robot name="pendulum">
  <link name="base"/>
  <link name="upper"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
</robot>)";

int main() {
  using namespace modalbrake;
  auto loaded = pinocchio::PinocchioModel::from_urdf_xml(kUrdf, pinocchio::ModelSpec{});
  if (!loaded) return std::printf("refused: %s\n", loaded.error.c_str()), 1;
  Vector<Dynamic> q = Vector<Dynamic>::Zero(2), dq = Vector<Dynamic>::Zero(2);
  ModelState<Dynamic> state(2);
  if (!loaded.model->dynamics(q, dq, state)) return 1;
  // Stretched out: M00 = I1 + I2 + m (0.5^2 + 1.5^2) = 0.002 + 2.5 (inertias about y).
  std::printf("modalbrake::pinocchio: M00 = %.4f kg m^2, g = [%.3f %.3f] Nm\n", state.M(0, 0), state.n[0], state.n[1]);
  return std::abs(state.M(0, 0) - 2.502) < 1e-9 ? 0 : 1;
}
