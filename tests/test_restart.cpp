// Restart at the level of the kernel and the checkpoint file: a Simulation saved at step k and
// restored (through the StateArchive alone, and through an HDF5 checkpoint written and read back)
// steps on bit for bit as the uninterrupted one, for every contact and bond law of the catalogue.
// The comparison is exact (memcmp): a restart that is off in the last bit would make a chaotic
// breakage run diverge within a few thousand steps.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "agglo/checkpoint_h5.hpp"
#include "agglo/lattice.hpp"
#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {

struct Variant {
  const char* name;
  ContactModel contact;
  BondModel bond;
  double rolling;
};

Material variant_material(const Variant& v) {
  Material m = v.contact == ContactModel::hertz_mindlin ? hertz(2.5e9, 0.25, 1400.0) : elastic_linear(2.5e9, 1400.0);
  m.bond.model = v.bond;
  if (v.bond == BondModel::flat_joint) {
    m.bond.flat_joint_elements = 4;
    m.bond.flat_joint_slit_fraction = 0.3;
  }
  m.contact.rolling_friction = v.rolling;
  m.bond.tensile_strength = 4e6;
  m.bond.cohesion = 4e6;
  m.bond.friction_angle = 20.0;
  m.bond.installation_gap = 0.05 * 0.5e-3;
  m.damping.viscous_ratio = 0.3;
  return m;
}

Simulation breaking_ball(const Material& m) {
  Particles p = fcc_ball(0.5e-3, 4.2e-3, m.density);
  place_above_floor(p, Vec3(0.4, 0.1, -12.0));
  Bonds b = install_bonds(p, m.bond, 5);
  SimulationOptions o;
  o.time_step = 5e-8;
  o.track_energy = true;
  return Simulation(std::move(p), std::move(b), floor_wall(), m, o);
}

void expect_same(const Simulation& a, const Simulation& b) {
  const std::size_t n = a.particles().size(), m = a.bonds().size();
  ASSERT_EQ(n, b.particles().size());
  ASSERT_EQ(m, b.bonds().size());
  EXPECT_EQ(a.step_count(), b.step_count());
  EXPECT_EQ(a.bonds_broken(), b.bonds_broken());
  EXPECT_EQ(0, std::memcmp(a.particles().position.data(), b.particles().position.data(), n * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(a.particles().velocity.data(), b.particles().velocity.data(), n * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(a.particles().angular_velocity.data(), b.particles().angular_velocity.data(), n * sizeof(Vec3)));
  EXPECT_EQ(0, std::memcmp(a.bonds().normal_force.data(), b.bonds().normal_force.data(), m * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(a.bonds().shear_force.data(), b.bonds().shear_force.data(), m * sizeof(Vec3)));
  EXPECT_EQ(a.wall_force(0), b.wall_force(0));
  const EnergyBudget ea = a.energy_budget(), eb = b.energy_budget();
  EXPECT_EQ(ea.damping, eb.damping);
  EXPECT_EQ(ea.friction, eb.friction);
  EXPECT_EQ(ea.bond_broken, eb.bond_broken);
  EXPECT_EQ(ea.wall_work, eb.wall_work);
  EXPECT_EQ(ea.initial, eb.initial);
}

class RestartLaws : public ::testing::TestWithParam<Variant> {};

TEST_P(RestartLaws, ARestoredSimulationStepsOnBitForBit) {
  const Material m = variant_material(GetParam());
  Simulation whole = breaking_ball(m);
  whole.run(1200);  // the ball is on the wall, bonds loaded, contacts with shear history
  StateArchive archive;
  whole.save_state(archive);
  whole.run(1500);
  EXPECT_GT(whole.bonds_broken(), 0u) << "the impact should break bonds (the state to restore must be rich)";

  // through the archive alone
  auto restored = restore_simulation(archive, m, SimulationOptions{});
  EXPECT_EQ(restored->step_count(), 1200u);
  restored->run(1500);
  expect_same(whole, *restored);

  // through an HDF5 checkpoint on disk
  const std::string path =
      (std::filesystem::temp_directory_path() / (std::string("agglo_restart_") + GetParam().name + ".h5")).string();
  write_checkpoint(path, archive, {{"step", "1200"}, {"note", GetParam().name}});
  const Checkpoint read = read_checkpoint(path);
  EXPECT_EQ(read.attributes.at("step"), "1200");
  EXPECT_EQ(read.attributes.at("note"), GetParam().name);
  EXPECT_EQ(read.archive.arrays().size(), archive.arrays().size());
  auto from_file = restore_simulation(read.archive, m, SimulationOptions{});
  from_file->run(1500);
  expect_same(whole, *from_file);
  std::filesystem::remove(path);
}

INSTANTIATE_TEST_SUITE_P(Catalogue, RestartLaws,
                         ::testing::Values(Variant{"linear_parallel", ContactModel::linear, BondModel::parallel, 0.0},
                                           Variant{"hertz_parallel", ContactModel::hertz_mindlin, BondModel::parallel, 0.0},
                                           Variant{"linear_flat_joint_rolling", ContactModel::linear,
                                                   BondModel::flat_joint, 0.5}),
                         [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(Checkpoint, ArraysOfEveryTypeAndShapeRoundTrip) {
  StateArchive a;
  a.put("x/f64", std::vector<double>{1.5, -0.0, 1e-310, 3.0});
  a.put("x/vec3", std::vector<Vec3>{Vec3(1, 2, 3), Vec3(-4, 5.5, 6)});
  a.put("x/empty", std::vector<double>{});
  a.put("y/i64", std::vector<std::int64_t>{-1, 42});
  a.put("y/u64", std::vector<std::uint64_t>{~0ull});
  a.put("y/u32", std::vector<std::uint32_t>{7, 8, 9});
  a.put_string("z/text", "isotropic_stress");
  std::vector<double> big(5000);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = 0.1 * static_cast<double>(i);
  a.put("z/big", big);  // deflated
  const std::string path = (std::filesystem::temp_directory_path() / "agglo_checkpoint_types.h5").string();
  write_checkpoint(path, a, {});
  const Checkpoint c = read_checkpoint(path);
  std::filesystem::remove(path);
  ASSERT_EQ(c.archive.arrays().size(), a.arrays().size());
  for (const auto& [name, array] : a.arrays()) {
    ASSERT_TRUE(c.archive.has(name)) << name;
    const StateArray& b = c.archive.arrays().at(name);
    EXPECT_EQ(b.type, array.type) << name;
    EXPECT_EQ(b.rows, array.rows) << name;
    EXPECT_EQ(b.cols, array.cols) << name;
    EXPECT_EQ(b.bytes, array.bytes) << name;
  }
  EXPECT_EQ(c.archive.string("z/text"), "isotropic_stress");
  // a missing array or one of another type is named
  std::vector<double> v;
  EXPECT_THROW(c.archive.get("nowhere", v), InputError);
  EXPECT_THROW(c.archive.get("y/i64", v), InputError);
  EXPECT_THROW(read_checkpoint(path), InputError);
}

}  // namespace
