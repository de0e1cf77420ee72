// A scene built in code, rendered into memory and to a file with the installed library.
//   consumer OUT.png     writes OUT.png and prints one line about the frame
#include <cstdio>

#include <ellipsoids/ellipsoids.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer OUT.png\n");
    return 2;
  }
  try {
    ellipsoids::SceneDescription description;
    ellipsoids::Material red{{0.1, 0, 0}, {0.8, 0.1, 0.1}, {0.6, 0.6, 0.6}, 40};
    description.ellipsoids.push_back({{0.5, 0.5, 0.5}, {0.3, 0.2, 0.25}, red});
    const ellipsoids::Scene scene = ellipsoids::Scene::FromDescription(description);

    ellipsoids::Renderer renderer;
    ellipsoids::RenderOptions options;
    options.width = 320, options.height = 240;
    const ellipsoids::Image image = renderer.Render(scene, options);
    const ellipsoids::Stats stats = renderer.RenderToFile(scene, options, argv[1]);
    std::printf("ellipsoids %s: %dx%d on %d threads (%s), %llu of %d pixels hit, written to %s\n",
                ellipsoids::Version(), image.width, image.height, stats.threads,
                stats.path.c_str(), static_cast<unsigned long long>(image.stats.hits),
                image.width * image.height, argv[1]);
  } catch (const ellipsoids::Error& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
  return 0;
}
