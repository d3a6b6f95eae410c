// Runs tools/scripts/convert_supr_npy.py (Debian's python3 + numpy) on pickled fixtures it
// generates: a .npy pickled dict with stand-ins for chumpy (shapedirs) and scipy.sparse
// (J_regressor) objects, and a plain .pkl. The converted files must load to exactly the model
// numpy wrote as plain arrays; and numpy must read what SaveSuprModel writes.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "core/file_util.h"
#include "fitting/supr_io.h"
#include "fitting/supr_test_models.h"

#ifndef FOOTSCAN_PYTHON3
#define FOOTSCAN_PYTHON3 "python3"
#endif

namespace footscan {
namespace {

namespace fs = std::filesystem;

// Fake chumpy and scipy modules, so that pickle records their classes as the released files do.
constexpr char kFixtureScript[] = R"PY(
import pickle, sys, types
import numpy as np

def fake_class(module_name, class_name):
    parts = module_name.split(".")
    for i in range(1, len(parts) + 1):
        sys.modules.setdefault(".".join(parts[:i]), types.ModuleType(".".join(parts[:i])))
    cls = type(class_name, (), {})
    cls.__module__ = module_name
    setattr(sys.modules[module_name], class_name, cls)
    return cls

Ch = fake_class("chumpy.ch", "Ch")
Csc = fake_class("scipy.sparse._csc", "csc_matrix")

rng = np.random.default_rng(5)
V, J, B = 30, 4, 3
v_template = rng.normal(size=(V, 3)) * 0.05
shapedirs = rng.normal(size=(V, 3, B)) * 0.01
posedirs = rng.normal(size=(V, 3, 4 * J)) * 0.001
weights = np.zeros((V, J))
for v in range(V):
    weights[v, v % J] = 0.7
    weights[v, (v + 1) % J] = 0.3
kintree = np.array([[4294967295, 0, 1, 1], [0, 1, 2, 3]], dtype=np.int64)
regressor = np.zeros((J, V))
for v in range(V):
    regressor[v % J, v] = 1.0 / len(range(v % J, V, J))
faces = np.array([[i, i + 1, i + 2] for i in range(V - 2)], dtype=np.int64)

shape_obj = Ch()
shape_obj.__dict__.update({"x": shapedirs, "_depends_on_deps": {}, "a": None})
sparse = Csc()
indptr, indices, data = [0], [], []
for col in range(V):
    rows = np.nonzero(regressor[:, col])[0]
    indices.extend(rows.tolist()); data.extend(regressor[rows, col].tolist())
    indptr.append(len(indices))
sparse.__dict__.update({"data": np.array(data), "indices": np.array(indices, dtype=np.int32),
                        "indptr": np.array(indptr, dtype=np.int32), "_shape": (J, V),
                        "maxprint": 50})
model = {"v_template": v_template, "shapedirs": shape_obj, "posedirs": posedirs,
         "weights": weights, "kintree_table": kintree, "J_regressor": sparse, "f": faces,
         "J": regressor @ v_template, "bs_style": "lbs", "vert_sym_idxs": np.arange(V)}
out = sys.argv[1]
np.save(out + "/fixture.npy", model, allow_pickle=True)
with open(out + "/fixture.pkl", "wb") as stream:
    pickle.dump(model, stream, protocol=2)
del model["f"]
np.save(out + "/no_faces.npy", model, allow_pickle=True)
np.savez_compressed(out + "/reference.npz", v_template=v_template, shapedirs=shapedirs,
                    posedirs=posedirs, weights=weights, kintree_table=kintree,
                    J_regressor=regressor, f=faces.astype(np.int32))
)PY";

// Reads back a file written by SaveSuprModel with numpy and checks it against the reference.
constexpr char kNumpyReadScript[] = R"PY(
import sys
import numpy as np
ours = np.load(sys.argv[1])
ref = np.load(sys.argv[2])
assert ours["v_template"].dtype == np.float64 and ours["f"].dtype == np.int32
for key in ("v_template", "shapedirs", "posedirs", "weights", "f"):
    assert ours[key].shape == ref[key].shape, key
    assert np.array_equal(ours[key], ref[key]), key
assert ours["kintree_table"][0, 0] == -1
assert np.array_equal(ours["kintree_table"][:, 1:], ref["kintree_table"][:, 1:])
assert ours["J_regressor"].shape == (12, 91)
print("numpy read ok")
)PY";

class SuprConvertTest : public ::testing::Test {
 protected:
  // The fixtures are generated once for all tests (python with numpy starts slowly).
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / "footscan_supr_convert_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    WriteFileAtomic(dir_ / "fixture.py", kFixtureScript);
    fixture_status_ = Run(dir_ / "fixture.py", dir_.string());
    fixture_log_ = Log();
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { ASSERT_EQ(fixture_status_, 0) << fixture_log_; }

  static int Run(const fs::path& script, const std::string& args) {
    const std::string command = std::string(FOOTSCAN_PYTHON3) + " " + script.string() + " " +
                                args + " > " + (dir_ / "log.txt").string() + " 2>&1";
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  static int Convert(const std::string& input, const std::string& output) {
    return Run(fs::path(FOOTSCAN_SOURCE_DIR) / "tools/scripts/convert_supr_npy.py",
               (dir_ / input).string() + " " + (dir_ / output).string());
  }
  static std::string Log() { return ReadFileToString(dir_ / "log.txt"); }

  static inline fs::path dir_;
  static inline int fixture_status_ = -1;
  static inline std::string fixture_log_;
};

void ExpectSameModel(const SuprModel& a, const SuprModel& b) {
  EXPECT_EQ(a.v_template, b.v_template);
  EXPECT_EQ(a.shapedirs, b.shapedirs);
  EXPECT_EQ(a.posedirs, b.posedirs);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.j_regressor, b.j_regressor);
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.faces, b.faces);
}

TEST_F(SuprConvertTest, PickledNpyWithChumpyAndSparseObjectsConverts) {
  ASSERT_EQ(Convert("fixture.npy", "converted.npz"), 0) << Log();
  EXPECT_NE(Log().find("V=30, J=4, B=3, F=28"), std::string::npos) << Log();
  EXPECT_NE(Log().find("dropped keys: bs_style, vert_sym_idxs"), std::string::npos) << Log();
  const SuprModel reference = LoadSuprModel(dir_ / "reference.npz");
  const SuprModel converted = LoadSuprModel(dir_ / "converted.npz");
  ExpectSameModel(converted, reference);
  EXPECT_EQ(converted.parents, (std::vector<int>{-1, 0, 1, 1}));
  EXPECT_EQ(converted.shapedirs.cols(), 3);
  // The (J, V) regressor is expanded per axis: joint 2's y row averages the y of vertices
  // 2, 6, ..., 26 (7 of them).
  EXPECT_DOUBLE_EQ(converted.j_regressor(3 * 2 + 1, 3 * 6 + 1), 1.0 / 7.0);
}

TEST_F(SuprConvertTest, PlainPickleConverts) {
  ASSERT_EQ(Convert("fixture.pkl", "from_pkl"), 0) << Log();  // no .npz suffix is appended
  ExpectSameModel(LoadSuprModel(dir_ / "from_pkl"), LoadSuprModel(dir_ / "reference.npz"));
}

TEST_F(SuprConvertTest, MissingKeyIsNamed) {
  EXPECT_EQ(Convert("no_faces.npy", "bad.npz"), 1);
  EXPECT_NE(Log().find("missing key(s) f"), std::string::npos) << Log();
  EXPECT_FALSE(fs::exists(dir_ / "bad.npz"));
}

TEST_F(SuprConvertTest, NumpyReadsSavedModels) {
  SaveSuprModel(dir_ / "ours.npz", LoadSuprModel(dir_ / "reference.npz"));
  WriteFileAtomic(dir_ / "read.py", kNumpyReadScript);
  EXPECT_EQ(Run(dir_ / "read.py", (dir_ / "ours.npz").string() + " " +
                                      (dir_ / "reference.npz").string()),
            0)
      << Log();
  EXPECT_NE(Log().find("numpy read ok"), std::string::npos) << Log();
}

}  // namespace
}  // namespace footscan
