// vc3d-mesh-quality: Chamfer, Hausdorff and F-score of a mesh against a reference mesh (the
// metrics vc3d-reconstruct writes), as JSON on stdout: measures meshes from any program alike.
#include <iostream>

#include "surface_run.h"
#include "tool_main.h"
#include "vc3d/geometry/mesh_quality.h"
#include "vc3d/geometry/point_io.h"

int main(int argc, char** argv) {
  namespace g = vc3d::geometry;
  CLI::App app{"vc3d-mesh-quality: prints the quality of a mesh against a reference mesh as JSON "
               "(Chamfer, Hausdorff, F-score from area-uniform samples and exact point-to-triangle "
               "distances; the metrics of vc3d-reconstruct's metrics.json)", "vc3d-mesh-quality"};
  vc3d::tools::CommonOptions opts;
  vc3d::tools::add_common_options(app, opts, /*config_required=*/false, /*output_required=*/false);
  std::string mesh_path, reference_path;
  g::MeshQualityOptions quality;
  app.add_option("--mesh", mesh_path, "Mesh to measure (.ply, .off or .obj)")->required();
  app.add_option("--reference", reference_path, "Reference mesh (.ply, .off or .obj)")->required();
  app.add_option("--samples", quality.samples, "Samples on each mesh")->check(CLI::Range(100, 100000000));
  return vc3d::tools::tool_main(app, argc, argv, [&] {
    vc3d::tools::configure_threads(opts.threads);
    const g::TriangleMesh mesh = g::read_mesh(mesh_path), reference = g::read_mesh(reference_path);
    nlohmann::json out = vc3d::tools::surface::to_json(g::mesh_quality(mesh, reference, quality));
    out["triangles"] = mesh.faces.rows();
    out["samples_per_mesh"] = quality.samples;
    out["distance"] = "point-to-triangle: exact Euclidean distance from each area-uniform sample to the other "
                      "mesh's closest triangle (CGAL AABB tree), not to its samples";
    std::cout << out.dump(2) << "\n";
    return 0;
  });
}
