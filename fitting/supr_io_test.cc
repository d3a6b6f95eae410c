#include "fitting/supr_io.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "core/file_util.h"
#include "fitting/npz.h"
#include "fitting/supr_forward.h"
#include "fitting/supr_test_models.h"

namespace footscan {
namespace {

namespace fs = std::filesystem;
using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

class SuprIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           (std::string("footscan_supr_io_test_") +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    model_ = MakeRandomSuprModel(
        {.num_vertices = 50, .num_joints = 7, .num_shape_coeffs = 4, .seed = 2});
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The model's arrays in the SUPR file layout, to be modified by the tests.
  struct Arrays {
    NpyArray v_template, shapedirs, posedirs, weights, kintree_table, j_regressor, f;
  };
  Arrays FileArrays(const SuprModel& m) const {
    auto doubles = [](const auto& matrix, std::vector<int64_t> shape) {
      const RowMajor row_major = matrix;
      return NpyArray::FromDoubles(std::move(shape), {row_major.data(),
                                                      static_cast<size_t>(row_major.size())});
    };
    const int64_t nv = m.num_vertices(), nj = m.num_joints();
    Arrays a;
    a.v_template = doubles(m.v_template, {nv, 3});
    a.shapedirs = doubles(m.shapedirs, {nv, 3, m.num_shape_coeffs()});
    a.posedirs = doubles(m.posedirs, {nv, 3, 4 * nj});
    a.weights = doubles(m.weights, {nv, nj});
    a.j_regressor = doubles(m.j_regressor, {3 * nj, 3 * nv + 1});
    std::vector<int32_t> kintree(2 * nj);
    for (int64_t j = 0; j < nj; ++j) {
      kintree[j] = m.parents[j];
      kintree[nj + j] = static_cast<int32_t>(j);
    }
    a.kintree_table = NpyArray::FromInt32s({2, nj}, kintree);
    a.f = NpyArray::FromInt32s({m.num_faces(), 3},
                               {m.faces.data(), static_cast<size_t>(m.faces.size())});
    return a;
  }
  fs::path Write(const Arrays& a, const std::string& name, const std::string& skip = "") const {
    NpzWriter writer;
    const std::pair<const char*, const NpyArray*> all[] = {
        {"v_template", &a.v_template}, {"shapedirs", &a.shapedirs},
        {"posedirs", &a.posedirs},     {"weights", &a.weights},
        {"kintree_table", &a.kintree_table}, {"J_regressor", &a.j_regressor},
        {"f", &a.f}};
    for (const auto& [key, array] : all) {
      if (key != skip) writer.Add(key, *array);
    }
    const fs::path path = dir_ / name;
    writer.Write(path);
    return path;
  }
  void ExpectLoadError(const fs::path& path, const std::vector<std::string>& fragments) const {
    try {
      LoadSuprModel(path);
      ADD_FAILURE() << "expected a ParseError";
    } catch (const ParseError& error) {
      const std::string message = error.what();
      EXPECT_NE(message.find(path.string()), std::string::npos) << message;
      for (const std::string& fragment : fragments) {
        EXPECT_NE(message.find(fragment), std::string::npos) << message;
      }
    }
  }

  fs::path dir_;
  SuprModel model_;
};

void ExpectSameModel(const SuprModel& a, const SuprModel& b, double tolerance) {
  EXPECT_LE((a.v_template - b.v_template).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LE((a.shapedirs - b.shapedirs).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LE((a.posedirs - b.posedirs).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LE((a.weights - b.weights).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_LE((a.j_regressor - b.j_regressor).cwiseAbs().maxCoeff(), tolerance);
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.faces, b.faces);
}

TEST_F(SuprIoTest, SaveLoadRoundTripIsExactAndDeterministic) {
  for (bool compress : {true, false}) {
    const fs::path path = dir_ / (compress ? "deflated.npz" : "stored.npz");
    SaveSuprModel(path, model_, {.compress = compress});
    const SuprModel loaded = LoadSuprModel(path);
    ExpectSameModel(loaded, model_, 0.0);
    EXPECT_EQ(loaded.joint_names, model_.joint_names);
    EXPECT_EQ(loaded.name, model_.name);
  }
  SaveSuprModel(dir_ / "again.npz", LoadSuprModel(dir_ / "deflated.npz"));
  EXPECT_EQ(ReadFileToString(dir_ / "deflated.npz"), ReadFileToString(dir_ / "again.npz"));
  // The rest joints J are written for SUPR compatibility.
  const NpyArray joints = NpzReader(dir_ / "stored.npz").Read("J");
  EXPECT_EQ(joints.shape, (std::vector<int64_t>{7, 3}));
  const SuprOutput rest = SuprForward(model_, SuprParams::Zero(model_));
  EXPECT_NEAR(joints.ToDoubles()[4], rest.rest_joints(1, 1), 1e-15);
}

// A body-sized joint tree (SUPR's 75 joints) on a smaller mesh: any V, J, B round-trips and
// evaluates identically after loading.
TEST_F(SuprIoTest, BodySizedJointTreeRoundTrips) {
  const SuprModel body = MakeRandomSuprModel(
      {.num_vertices = 1500, .num_joints = 75, .num_shape_coeffs = 20, .seed = 8});
  SaveSuprModel(dir_ / "body.npz", body);
  const SuprModel loaded = LoadSuprModel(dir_ / "body.npz");
  ExpectSameModel(loaded, body, 0.0);
  SuprParams params = SuprParams::Zero(body, 20);
  for (int i = 0; i < params.pose.size(); ++i) params.pose(i) = 0.01 * (i % 7 - 3);
  params.betas.setConstant(0.5);
  const SuprOutput a = SuprEvaluator(body).Evaluate(params);
  const SuprOutput b = SuprEvaluator(loaded).Evaluate(params);
  EXPECT_EQ(a.vertices, b.vertices);
}

TEST_F(SuprIoTest, LoadsPlainSuprFilesWithFloat32AndOtherIntegerTypes) {
  Arrays a = FileArrays(model_);
  // float32 everywhere, uint32 kinematic tree with the 4294967295 sentinel, int64 faces.
  for (NpyArray* array : {&a.v_template, &a.shapedirs, &a.posedirs, &a.weights, &a.j_regressor}) {
    const std::vector<double> values = array->ToDoubles();
    array->dtype = NpyDtype::kFloat32;
    array->data.resize(values.size() * 4);
    for (size_t i = 0; i < values.size(); ++i) {
      const float value = static_cast<float>(values[i]);
      std::memcpy(array->data.data() + 4 * i, &value, 4);
    }
  }
  std::vector<int64_t> kintree = a.kintree_table.ToInt64s();
  a.kintree_table.dtype = NpyDtype::kUInt32;
  a.kintree_table.data.resize(kintree.size() * 4);
  kintree[0] = 4294967295LL;
  for (size_t i = 0; i < kintree.size(); ++i) {
    const uint32_t value = static_cast<uint32_t>(kintree[i]);
    std::memcpy(a.kintree_table.data.data() + 4 * i, &value, 4);
  }
  const std::vector<int64_t> faces = a.f.ToInt64s();
  a.f.dtype = NpyDtype::kInt64;
  a.f.data.resize(faces.size() * 8);
  std::memcpy(a.f.data.data(), faces.data(), a.f.data.size());
  const SuprModel loaded = LoadSuprModel(Write(a, "supr_f32.npz"));
  // float32 keeps 24 bits: relative error <= 2^-24 of values below 1.
  ExpectSameModel(loaded, model_, 6e-8);
  EXPECT_EQ(loaded.name, "supr_f32");
  EXPECT_TRUE(loaded.joint_names.empty());
  EXPECT_EQ(loaded.parents[0], -1);
}

TEST_F(SuprIoTest, SmplStyleRegressorIsExpandedPerAxis) {
  Arrays a = FileArrays(model_);
  const int nv = model_.num_vertices(), nj = model_.num_joints();
  Eigen::MatrixXd small(nj, nv);
  for (int j = 0; j < nj; ++j) {
    for (int v = 0; v < nv; ++v) small(j, v) = model_.j_regressor(3 * j, 3 * v);
  }
  const RowMajor row_major = small;
  a.j_regressor = NpyArray::FromDoubles({nj, nv}, {row_major.data(), row_major.size() * 1ul});
  const SuprModel loaded = LoadSuprModel(Write(a, "smpl_regressor.npz"));
  EXPECT_EQ(loaded.j_regressor.rows(), 3 * nj);
  EXPECT_EQ(loaded.j_regressor.cols(), 3 * nv + 1);
  EXPECT_EQ(loaded.j_regressor.leftCols(3 * nv), model_.j_regressor.leftCols(3 * nv));
  EXPECT_EQ(loaded.j_regressor.col(3 * nv).norm(), 0.0);
}

TEST_F(SuprIoTest, MissingKeyIsNamed) {
  for (const std::string key : {"v_template", "shapedirs", "posedirs", "weights",
                                "kintree_table", "J_regressor", "f"}) {
    ExpectLoadError(Write(FileArrays(model_), "missing_" + key + ".npz", key),
                    {key + ": missing key"});
  }
}

TEST_F(SuprIoTest, WrongShapeIsNamed) {
  Arrays a = FileArrays(model_);
  a.posedirs.shape = {50, 3, 7, 4};  // same bytes, wrong rank
  ExpectLoadError(Write(a, "posedirs_rank.npz"),
                  {"posedirs", "shape (50, 3, 7, 4)", "(V, 3, 4J) = (50, 3, 28)"});
  a = FileArrays(model_);
  a.weights.shape = {25, 14};
  ExpectLoadError(Write(a, "weights.npz"), {"weights", "(25, 14)", "(V, J) = (50, 7)"});
  a = FileArrays(model_);
  a.j_regressor.shape = {151, 21};
  ExpectLoadError(Write(a, "regressor.npz"), {"J_regressor", "(3J, 3V+1) = (21, 151)"});
  a = FileArrays(model_);
  a.f.shape = {static_cast<int64_t>(model_.num_faces() * 3)};
  ExpectLoadError(Write(a, "faces.npz"), {"f: shape", "(F, 3)"});
}

TEST_F(SuprIoTest, WrongDtypeIsNamed) {
  Arrays a = FileArrays(model_);
  a.f = NpyArray::FromDoubles({model_.num_faces(), 3}, a.f.ToDoubles());
  ExpectLoadError(Write(a, "float_faces.npz"), {"f: dtype <f8", "integer"});
  a = FileArrays(model_);
  std::vector<int32_t> ints(model_.num_vertices() * 3, 0);
  a.v_template = NpyArray::FromInt32s({model_.num_vertices(), 3}, ints);
  ExpectLoadError(Write(a, "int_template.npz"), {"v_template: dtype <i4", "float32 or float64"});
}

TEST_F(SuprIoTest, BadContentIsNamed) {
  Arrays a = FileArrays(model_);
  std::vector<int64_t> kintree = a.kintree_table.ToInt64s();
  std::vector<int32_t> k32(kintree.begin(), kintree.end());
  k32[3] = 5;  // joint 3's parent after it
  a.kintree_table = NpyArray::FromInt32s({2, 7}, k32);
  ExpectLoadError(Write(a, "order.npz"), {"kintree_table", "joint 3 has parent 5",
                                          "parents must precede"});
  k32 = std::vector<int32_t>(kintree.begin(), kintree.end());
  k32[0] = 0;  // the root's parent inside the joint range
  a.kintree_table = NpyArray::FromInt32s({2, 7}, k32);
  ExpectLoadError(Write(a, "root.npz"), {"column 0 (the root) has parent 0"});
  a = FileArrays(model_);
  std::vector<int64_t> faces = a.f.ToInt64s();
  std::vector<int32_t> f32(faces.begin(), faces.end());
  f32[4] = 50;
  a.f = NpyArray::FromInt32s({model_.num_faces(), 3}, f32);
  ExpectLoadError(Write(a, "face_index.npz"), {"face 1 has vertex index 50, expected 0..49"});
  a = FileArrays(model_);
  std::vector<double> values = a.weights.ToDoubles();
  values[10] = std::nan("");
  a.weights = NpyArray::FromDoubles(a.weights.shape, values);
  ExpectLoadError(Write(a, "nan.npz"), {"weights: element 10 is nan"});
}

// A loaded model always passes ValidateSuprModel: an empty joint name (two newlines in a row,
// or a trailing one short of the count) is a load error, as the fuzz target checks.
TEST_F(SuprIoTest, EmptyJointNamesAreRejected) {
  const SuprModel small =
      MakeRandomSuprModel({.num_vertices = 6, .num_joints = 3, .num_shape_coeffs = 1, .seed = 3});
  const Arrays a = FileArrays(small);
  for (const std::string names : {"root\n\ntoe", "root\nmid\n\n", "\nmid\ntoe"}) {
    NpzWriter writer;
    writer.Add("v_template", a.v_template);
    writer.Add("shapedirs", a.shapedirs);
    writer.Add("posedirs", a.posedirs);
    writer.Add("weights", a.weights);
    writer.Add("kintree_table", a.kintree_table);
    writer.Add("J_regressor", a.j_regressor);
    writer.Add("f", a.f);
    writer.Add("joint_names", NpyArray::FromBytes({reinterpret_cast<const uint8_t*>(names.data()),
                                                   names.size()}));
    const fs::path path = dir_ / "names.npz";
    writer.Write(path);
    ExpectLoadError(path, {"joint_names", "is empty, expected one non-empty name per line"});
  }
}

TEST_F(SuprIoTest, NewerFormatVersionIsRejected) {
  Arrays a = FileArrays(model_);
  NpzWriter writer;
  const int32_t version = kSuprFileFormatVersion + 1;
  writer.Add("footscan_format_version", NpyArray::FromInt32s({1}, {&version, 1}));
  const fs::path path = Write(a, "plain.npz");
  // Re-write with the version key added in front of the same arrays.
  const NpzReader plain(path);
  for (const std::string& key : plain.keys()) writer.Add(key, plain.Read(key));
  writer.Write(dir_ / "newer.npz");
  ExpectLoadError(dir_ / "newer.npz", {"footscan_format_version"});
}

TEST_F(SuprIoTest, SaveRejectsInconsistentModels) {
  SuprModel bad = model_;
  bad.posedirs.conservativeResize(bad.posedirs.rows(), bad.posedirs.cols() - 1);
  EXPECT_THROW(SaveSuprModel(dir_ / "bad.npz", bad), InvalidArgument);
  bad = model_;
  bad.parents[2] = 4;
  EXPECT_THROW(SaveSuprModel(dir_ / "bad.npz", bad), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir_ / "bad.npz"));
}

}  // namespace
}  // namespace footscan
