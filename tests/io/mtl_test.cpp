// MTL material libraries (lib/io/mtl.h): what convert carries from a textured OBJ to glTF.
#include <catch2/catch.hpp>

#include <fstream>

#include "io/image.h"
#include "io/mesh_io.h"
#include "io/mtl.h"
#include "io_test_util.h"
#include "support/test_support.h"

using namespace retex;
using namespace retex::io;

TEST_CASE("MTL: Kd, d / Tr, map_Kd with options and spaces, the rest is listed as dropped", "[io][mtl]") {
  const MtlLibrary lib = parseMtl(
      "# comment\nnewmtl wood\nKa 0 0 0\nKd 0.8 0.5 0.2\nKs 0.5 0.5 0.5\nd 1\nmap_Kd -s 2 2 1 -bm 1 my wood.png\n"
      "map_Bump b.png\n\nnewmtl glass\r\nKd 0.9\r\nTr 0.25\r\n",
      "lib.mtl");
  REQUIRE(lib.materials.size() == 2);
  const MtlMaterial* wood = lib.find("wood");
  REQUIRE(wood);
  CHECK(wood->color == cv::Vec4f(0.8f, 0.5f, 0.2f, 1));
  CHECK(wood->map_kd == "my wood.png");
  const MtlMaterial* glass = lib.find("glass");
  REQUIRE(glass);
  CHECK(glass->color == cv::Vec4f(0.9f, 0.9f, 0.9f, 0.75f));
  CHECK(glass->map_kd.empty());
  CHECK(lib.find("steel") == nullptr);
  CHECK(lib.dropped == std::vector<std::string>{"Ka", "Ks", "map_Kd -s", "map_Kd -bm", "map_Bump"});
}

TEST_CASE("MTL: malformed libraries are refused naming the line", "[io][mtl]") {
  REQUIRE_INVALID_INPUT(parseMtl("Kd 1 1 1\n", "a.mtl"), "before any newmtl");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nKd 1 x 1\n", "a.mtl"), "a.mtl:2");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nKd -1 1 1\n", "a.mtl"), "[0, 1]");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nd 1.5\n", "a.mtl"), "[0, 1]");
  CHECK(parseMtl("newmtl a\nKd 2 1 0.5\n", "a.mtl").materials[0].color == cv::Vec4f(1, 1, 0.5f, 1));
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nKd 1 1\n", "a.mtl"), "1 or 3 numbers");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nmap_Kd -s 1 1 1\n", "a.mtl"), "without a file name");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl a\nnewmtl a\n", "a.mtl"), "defined twice");
  REQUIRE_INVALID_INPUT(parseMtl("newmtl \xff\xfe\n", "a.mtl"), "UTF-8");
  REQUIRE_INVALID_INPUT(parseMtl(std::string("newmtl a\0b\n", 11), "a.mtl"), "NUL");
  CHECK(parseMtl("", "empty.mtl").materials.empty());
}

TEST_CASE("MTL: an OBJ's materials become export materials, what is missing is noted", "[io][mtl]") {
  const fs::path dir = retex::test::freshTempDir("mtl_obj");
  cv::Mat tex(4, 4, CV_32FC3, cv::Scalar(0.2, 0.4, 0.6));
  writeImage(dir / "tex.png", tex);
  retex::test::writeBytes(dir / "m.mtl", "newmtl red\nKd 1 0 0\nd 0.5\nnewmtl textured\nKd 0.8 0.8 0.8\nmap_Kd tex.png\n"
                                          "newmtl lost\nmap_Kd nowhere.png\n");
  retex::test::writeBytes(dir / "m.obj",
                          "mtllib m.mtl\nmtllib missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                          "g a\nusemtl red\nf 1/1 2/2 3/3\ng b\nusemtl textured\nf 2/2 4/1 3/3\n"
                          "g c\nusemtl lost\nf 1/1 3/3 4/2\ng d\nusemtl unknown\nf 1/1 4/2 2/3\n");
  const Mesh mesh = readMesh(dir / "m.obj");
  REQUIRE(mesh.partCount() == 4);
  std::vector<std::string> notes;
  const std::vector<Material> mats = objMaterials(dir / "m.obj", mesh, notes);
  REQUIRE(mats.size() == 4);
  CHECK(mats[0].name == "red");
  CHECK(mats[0].base_color == cv::Vec4f(1, 0, 0, 0.5f));
  CHECK(mats[0].texture.empty());
  CHECK(mats[1].base_color == cv::Vec4f(1, 1, 1, 1));  // textured: the placeholder Kd is not applied
  REQUIRE_FALSE(mats[1].texture.empty());
  CHECK(mats[1].texture.at<cv::Vec3f>(0, 0)[1] == Approx(0.4f).margin(0.003f));
  CHECK(mats[2].texture.empty());
  CHECK(mats[3].name == "d");
  std::string all;
  for (const auto& n : notes) all += n + "\n";
  INFO(all);
  CHECK(all.find("'missing.mtl' not found") != std::string::npos);
  CHECK(all.find("'nowhere.png' of material 'lost' not found") != std::string::npos);
  CHECK(all.find("'unknown' of part 'd' is in no material library") != std::string::npos);
  CHECK(objMaterialLibraries("mtllib a b.mtl # x\n  mtllib c.mtl\nmtllibx y\n") ==
        std::vector<std::string>{"a b.mtl", "c.mtl"});
}
