// Particle CSV input, bond installation and material validation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "agglo/csv.hpp"
#include "agglo/particles_csv.hpp"
#include "agglo/summary_file.hpp"
#include "helpers.hpp"

using namespace agglo;
using namespace agglo::test;

namespace {
std::string write_temp(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}
}  // namespace

TEST(ParticleCsv, ColumnsAreFoundByHeaderInAnyOrderAndExtraColumnsIgnored) {
  const std::string path = write_temp("agglo_cols.csv",
                                      "# a comment line\n"
                                      "id,radius,z,y,x,wz,vx\n"
                                      "7,0.001,3,2,1,5,-4\n"
                                      "8,0.002,0,0,0,0,0\n");
  const Particles p = read_particles_csv(path, 1000.0);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p.position[0], Vec3(1, 2, 3));
  EXPECT_EQ(p.velocity[0], Vec3(-4, 0, 0));
  EXPECT_EQ(p.angular_velocity[0], Vec3(0, 0, 5));
  EXPECT_DOUBLE_EQ(p.radius[1], 0.002);
  // m = 4/3 pi rho R^3, I = 2/5 m R^2
  EXPECT_DOUBLE_EQ(p.mass[1], 4.0 / 3.0 * M_PI * 1000.0 * 8e-9);
  EXPECT_DOUBLE_EQ(p.inertia[1], 0.4 * p.mass[1] * 4e-6);
}

TEST(ParticleCsv, WriteThenReadRoundTripsExactly) {
  Particles p;
  p.add({0.1, 1.0 / 3.0, -2e-7}, 0.00051234567, 1400.0, {1e-3, 2, 3}, {4, 5, 6});
  const auto path = (std::filesystem::temp_directory_path() / "agglo_roundtrip.csv").string();
  write_particles_csv(path, p);
  const Particles q = read_particles_csv(path, 1400.0);
  ASSERT_EQ(q.size(), 1u);
  EXPECT_EQ(q.position[0], p.position[0]);
  EXPECT_EQ(q.velocity[0], p.velocity[0]);
  EXPECT_EQ(q.angular_velocity[0], p.angular_velocity[0]);
  EXPECT_EQ(q.radius[0], p.radius[0]);
}

TEST(ParticleCsv, BadValuesNameFileLineAndColumn) {
  const std::string path = write_temp("agglo_bad.csv", "x,y,z,radius\n0,0,0,1e-3\n0,zz,0,1e-3\n");
  try {
    read_particles_csv(path, 1000.0);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("agglo_bad.csv:3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("column 2 (y)"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'zz'"), std::string::npos) << msg;
  }
}

TEST(BondInstallation, BondsJoinExactlyThePairsBelowTheGap) {
  // Three spheres on a line with gaps 0.5e-4 and 1.5e-4 and the installation gap 1e-4: one bond.
  Particles p;
  p.add({0, 0, 0}, 1e-3, 1000.0);
  p.add({2e-3 + 0.5e-4, 0, 0}, 1e-3, 1000.0);
  p.add({4e-3 + 2.0e-4, 0, 0}, 1e-3, 1000.0);
  BondParameters bp;
  bp.installation_gap = 1e-4;
  const Bonds b = install_bonds(p, bp, 1);
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b.a[0], 0u);
  EXPECT_EQ(b.b[0], 1u);
  EXPECT_DOUBLE_EQ(b.rest_length[0], 2e-3 + 0.5e-4);
}

TEST(BondInstallation, StrengthsFollowTheTruncatedNormalAndTheSeed) {
  // 4,000 bonds of an FCC ball: the sample mean and std of the strengths match the requested
  // 5 MPa and 1 MPa within 3 standard errors (truncation at 0 is 5 sigma away: negligible);
  // the same seed gives the same strengths, another seed others.
  Particles p = fcc_ball(0.5e-3, 5e-3, 1000.0);
  BondParameters bp;
  bp.installation_gap = 1e-5;
  bp.tensile_strength = 5e6;
  bp.tensile_strength_std = 1e6;
  const Bonds b1 = install_bonds(p, bp, 42), b2 = install_bonds(p, bp, 42), b3 = install_bonds(p, bp, 43);
  ASSERT_GT(b1.size(), 3000u);
  double sum = 0, sum2 = 0;
  for (double s : b1.tensile_strength) {
    sum += s;
    sum2 += s * s;
  }
  const double n = static_cast<double>(b1.size());
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 5e6, 3.0 * 1e6 / std::sqrt(n));
  EXPECT_NEAR(sd, 1e6, 3.0 * 1e6 / std::sqrt(2.0 * n));
  EXPECT_EQ(b1.tensile_strength, b2.tensile_strength);
  EXPECT_NE(b1.tensile_strength, b3.tensile_strength);
  // cohesion has no std: constant
  for (double c : b1.cohesion) EXPECT_EQ(c, bp.cohesion);
}

TEST(MaterialValidation, NonPhysicalParametersAreNamed) {
  Material m;
  m.bond.effective_modulus = -1.0;
  try {
    validate(m);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bond.effective_modulus = -1"), std::string::npos) << e.what();
  }
  Material nan_density;
  nan_density.density = std::nan("");
  EXPECT_THROW(validate(nan_density), InputError);
}

TEST(ParallelBond, ABrokenBondLeavesAFrictionalContact) {
  // Break a bond by pulling, then push the pair back together: the ordinary contact must repel
  // them again with the linear law's stiffness (peak force v sqrt(mu k_n), k_n = pi R E_c / 2).
  Material m = elastic_linear(1e9, 2000.0);
  m.bond.tensile_strength = 1e5;
  const double radius = 1e-3;
  Particles p;
  p.add({0, 0, 0}, radius, m.density, {-0.5, 0, 0});
  p.add({2 * radius, 0, 0}, radius, m.density, {0.5, 0, 0});
  Bonds b = install_bonds(p, m.bond, 1);
  const double mass = p.mass[0];
  SimulationOptions o;
  Simulation sim(std::move(p), std::move(b), {}, m, o);
  sim.run(200);
  ASSERT_EQ(sim.bonds().status[0], BondStatus::broken_tensile);
  // reverse the motion: they come back at 1 m/s relative speed
  auto& q = sim.particles();
  q.velocity[0] = Vec3(0.5, 0, 0);
  q.velocity[1] = Vec3(-0.5, 0, 0);
  double peak = 0.0;
  for (int s = 0; s < 4000; ++s) {
    sim.step();
    peak = std::max(peak, sim.particles().force[0].norm());
  }
  const double kn = M_PI * radius * radius * 1e9 / (2 * radius);
  const double expected = 1.0 * std::sqrt(0.5 * mass * kn);
  EXPECT_NEAR(peak, expected, 0.02 * expected);
  EXPECT_LT(sim.particles().velocity[0].x(), 0.0) << "they bounced apart";
}

TEST(SummaryFile, ReadsKeysAtTheirDepthWithEscapesWhateverTheOrder) {
  // What the text search of the campaign and validate once got wrong: a key inside a string or
  // a nested object, an escaped quote, keys in another order, a file cut short.
  const auto dir = std::filesystem::temp_directory_path() / "agglo_summary_file_test";
  std::filesystem::create_directories(dir);
  const auto path = dir / "summary.json";
  {
    std::ofstream out(path);
    out << R"({"error": "a \"status\": \"completed\" inside a message", "specimen": {"damage_ratio": 0.5, "porosity": 0.38},
              "damage_ratio": 0.25, "max_wall_force": 1.5e3, "steps": 940, "status": "failed", "config_hash": "00ff"})";
  }
  const SummaryFile s = read_summary_file(path);
  EXPECT_TRUE(s.found);
  EXPECT_TRUE(s.parsed);
  EXPECT_EQ(s.status, "failed");
  EXPECT_FALSE(s.completed());
  EXPECT_EQ(s.error, "a \"status\": \"completed\" inside a message");
  EXPECT_EQ(s.config_hash, "00ff");
  EXPECT_EQ(s.number("damage_ratio"), 0.25);  // the top level's, not the nested one met first
  EXPECT_EQ(s.number("porosity"), 0.38);      // nested numbers where the top level has none
  EXPECT_EQ(s.field("max_wall_force"), "1500");  // the writer's shortest round-trip form
  EXPECT_EQ(s.field("steps"), "940");
  EXPECT_TRUE(std::isnan(s.number("absent")));
  {
    std::ofstream out(path);
    out << R"({"status": "compl)";
  }
  const SummaryFile cut = read_summary_file(path);
  EXPECT_TRUE(cut.found);
  EXPECT_FALSE(cut.parsed);
  EXPECT_FALSE(cut.completed());
  EXPECT_FALSE(read_summary_file(dir / "none.json").found);
  std::filesystem::remove_all(dir);
}

TEST(CsvReader, FieldsAsSpreadsheetsWriteThem) {
  // A byte-order mark, CRLF, a comment and a blank line, spaces around fields, a quoted field
  // holding a comma and a doubled quote, an empty field: the cells and their start columns
  // counted by hand.
  std::istringstream in("\xEF\xBB\xBF" "a, b ,c\r\n# a comment\r\n\r\n1,\"x, \"\"y\"\"\",\r\n");
  CsvReader csv(in, "t.csv");
  CsvLine line;
  ASSERT_TRUE(csv.next(line));
  EXPECT_EQ(line.number, 1u);
  EXPECT_EQ(line.cells, (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(line.columns, (std::vector<int>{1, 3, 7}));
  ASSERT_TRUE(csv.next(line));
  EXPECT_EQ(line.number, 4u);
  EXPECT_EQ(line.cells, (std::vector<std::string>{"1", "x, \"y\"", ""}));
  EXPECT_EQ(line.columns, (std::vector<int>{1, 3, 14}));
  EXPECT_FALSE(csv.next(line));
  std::istringstream open_quote("a,b\n1,\"2\n");
  CsvReader bad(open_quote, "u.csv");
  ASSERT_TRUE(bad.next(line));
  try {
    bad.next(line);
    ADD_FAILURE() << "an open quote was accepted";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "u.csv:2:3: unterminated quote");
  }
  EXPECT_THROW(CsvReader("/nonexistent/agglo.csv", "particle file x"), InputError);
}
