// docker/: no Docker engine runs on these machines, so the Dockerfile and
// the compose file are checked against the repository and the build tree:
// the build stage runs the README's install script, the runtime stage
// installs no development packages and copies binaries this build really
// produces, and the runtime package list derived from the binaries names
// the libraries they load.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "testing/test_util.h"

namespace semmap {
namespace {

namespace fs = std::filesystem;

std::string readFile(const fs::path& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

/// The Dockerfile's instructions with line continuations joined, grouped
/// by stage (one vector per FROM).
std::vector<std::vector<std::string>> stages(const std::string& text) {
  std::vector<std::vector<std::string>> out;
  std::istringstream in(text);
  std::string line, current;
  while (std::getline(in, line)) {
    if (current.empty() && (line.empty() || line[0] == '#')) continue;
    if (!line.empty() && line.back() == '\\') {
      current += line.substr(0, line.size() - 1) + " ";
      continue;
    }
    current += line;
    if (current.rfind("FROM ", 0) == 0) out.emplace_back();
    if (!out.empty()) out.back().push_back(current);
    current.clear();
  }
  return out;
}

std::string relativeToBuild(const std::string& binary) {
  return fs::relative(fs::path(binary), fs::path(SEMMAP_BINARY_DIR)).generic_string();
}

TEST(DockerFiles, BuildStageRunsTheInstallScriptAndBuildsTheBinaries) {
  const auto s = stages(readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/Dockerfile"));
  ASSERT_GE(s.size(), 2u);
  EXPECT_EQ(s[0][0].rfind("FROM debian:12 ", 0), 0u) << s[0][0];
  bool copies_script = false, runs_script = false, builds = false;
  for (const std::string& i : s[0]) {
    if (i.rfind("COPY", 0) == 0 && i.find("scripts/install-deps.sh") != std::string::npos)
      copies_script = true;
    if (i.rfind("RUN", 0) == 0 && i.find("scripts/install-deps.sh") != std::string::npos)
      runs_script = copies_script;
    if (i.rfind("RUN", 0) == 0 && i.find("--target semmap-server semmap") != std::string::npos)
      builds = true;
  }
  EXPECT_TRUE(runs_script) << "the build stage must COPY and then RUN scripts/install-deps.sh";
  EXPECT_TRUE(builds);
  // The script the Dockerfile runs is the one the README runs.
  EXPECT_TRUE(fs::exists(fs::path(SEMMAP_SOURCE_DIR) / "scripts/install-deps.sh"));
  EXPECT_NE(readFile(fs::path(SEMMAP_SOURCE_DIR) / "README.md").find("scripts/install-deps.sh"),
            std::string::npos);
}

TEST(DockerFiles, RuntimeStageCopiesTheBuiltBinariesAndNoToolchain) {
  const auto s = stages(readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/Dockerfile"));
  ASSERT_GE(s.size(), 2u);
  const std::vector<std::string>& runtime = s.back();
  EXPECT_EQ(runtime[0].rfind("FROM debian:12-slim ", 0), 0u) << runtime[0];
  std::vector<std::string> copied;
  for (const std::string& i : runtime) {
    EXPECT_EQ(i.find("install-deps.sh"), std::string::npos) << i;
    EXPECT_EQ(i.find("-dev"), std::string::npos) << "no development packages at run time: " << i;
    const std::string prefix = "COPY --from=build /src/build/";
    if (i.rfind(prefix, 0) == 0)
      copied.push_back(i.substr(prefix.size(), i.find(' ', prefix.size()) - prefix.size()));
  }
  for (const std::string binary : {SEMMAP_SERVER_BINARY, SEMMAP_CLI_BINARY}) {
    ASSERT_TRUE(fs::exists(binary)) << binary;
    const std::string rel = relativeToBuild(binary);
    EXPECT_NE(std::find(copied.begin(), copied.end(), rel), copied.end())
        << "the runtime stage must copy build/" << rel << " (the build puts the binary there)";
  }
  for (const std::string& rel : copied) {
    EXPECT_TRUE(fs::exists(fs::path(SEMMAP_BINARY_DIR) / rel))
        << "the Dockerfile copies build/" << rel << ", which this build does not produce";
  }
}

TEST(DockerFiles, ComposeRunsTheServerWithAModelVolume) {
  const std::string dockerfile = readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/Dockerfile");
  const std::string compose = readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/compose.yaml");
  EXPECT_NE(dockerfile.find("\"--model-dir\", \"/models\""), std::string::npos);
  EXPECT_NE(compose.find(":/models"), std::string::npos) << compose;
  EXPECT_NE(compose.find("dockerfile: docker/Dockerfile"), std::string::npos) << compose;
  // Published on the host's loopback only.
  EXPECT_NE(compose.find("\"127.0.0.1:50051:50051\""), std::string::npos) << compose;
}

TEST(DockerFiles, TlsAndTokensFromSecretsAndAnUnprivilegedHealthCheck) {
  const std::string dockerfile = readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/Dockerfile");
  const std::string compose = readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/compose.yaml");
  // Beyond loopback semmap-server refuses to start without TLS and tokens;
  // the image's default command and compose take both from /secrets.
  for (const std::string* file : {&dockerfile, &compose}) {
    EXPECT_NE(file->find("\"--tls-cert\", \"/secrets/server.crt\""), std::string::npos) << *file;
    EXPECT_NE(file->find("\"--tls-key\", \"/secrets/server.key\""), std::string::npos) << *file;
    EXPECT_NE(file->find("\"--auth-tokens\", \"/secrets/tokens.txt\""), std::string::npos) << *file;
  }
  EXPECT_NE(compose.find(":/secrets:ro"), std::string::npos) << compose;
  for (const char* port : {"9464:9464", "50051:50051"}) {
    const auto at = compose.find(port);
    ASSERT_NE(at, std::string::npos) << port;
    EXPECT_EQ(compose.substr(at - 11, 11), "\"127.0.0.1:") << port;
  }
  // The health check asks the standard health service (no token), not the
  // admin-only stats.
  EXPECT_NE(dockerfile.find("semmap health"), std::string::npos) << dockerfile;
  EXPECT_EQ(dockerfile.find("semmap stats"), std::string::npos) << dockerfile;
}

TEST(DockerFiles, RuntimePackagesComeFromTheBinaries) {
  testing::TempDir tmp;
  const std::string script = (fs::path(SEMMAP_SOURCE_DIR) / "docker/runtime-packages.sh").string();
  const std::string cmd = script + " --copy-unowned " + tmp.file("lib") + " " +
                          SEMMAP_SERVER_BINARY + " > " + tmp.file("packages.txt") + " 2> " +
                          tmp.file("err.txt");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << readFile(tmp.file("err.txt"));
  const std::string packages = readFile(tmp.file("packages.txt"));
  for (const char* expected : {"libgrpc++1.51", "libopencv-core406", "liboctomap1.9", "libc6"}) {
    EXPECT_NE(packages.find(std::string(expected) + "\n"), std::string::npos) << expected << " in\n"
                                                                              << packages;
  }
  EXPECT_EQ(packages.find("-dev\n"), std::string::npos) << packages;
  // Our own shared library is not in any package: it is copied instead.
  EXPECT_TRUE(fs::exists(tmp.file("lib/libsemmap_map.so"))) << readFile(tmp.file("err.txt"));
}

TEST(DockerFiles, RuntimeBinariesLoadNoGui) {
  // The annotation window (semmap-annotate-gui) is the only program that
  // links HighGUI and with it Qt5; the binaries the image ships must not
  // load either, or the runtime stage would pull in Qt.
  testing::TempDir tmp;
  for (const std::string binary : {SEMMAP_SERVER_BINARY, SEMMAP_CLI_BINARY}) {
    const std::string out = tmp.file("ldd.txt");
    ASSERT_EQ(std::system(("ldd " + binary + " > " + out).c_str()), 0) << binary;
    const std::string libs = readFile(out);
    EXPECT_EQ(libs.find("libopencv_highgui"), std::string::npos) << binary << "\n" << libs;
    EXPECT_EQ(libs.find("libQt5"), std::string::npos) << binary << "\n" << libs;
  }
  const std::string dockerfile = readFile(fs::path(SEMMAP_SOURCE_DIR) / "docker/Dockerfile");
  EXPECT_EQ(dockerfile.find("semmap-annotate-gui"), std::string::npos);
}

}  // namespace
}  // namespace semmap
