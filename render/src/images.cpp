// PNG files and montages of rendered images.
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkRenderer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "agglo/render.hpp"
#include "osmesa_context.hpp"
#include "vtk_window.hpp"

namespace agglo::render {

void write_png(const Image& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0) throw std::runtime_error(path + ": empty image");
  vtkNew<vtkImageData> data;
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<std::uint8_t*>(data->GetScalarPointer());
  const std::size_t row = static_cast<std::size_t>(image.width) * 3;
  for (int y = 0; y < image.height; ++y)  // VTK images are bottom-up as well
    std::copy_n(image.rgb.data() + static_cast<std::size_t>(image.height - 1 - y) * row, row,
                dst + static_cast<std::size_t>(y) * row);
  const std::string tmp = path + ".tmp";
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(tmp.c_str());
  writer->SetInputData(data);
  writer->Write();
  if (writer->GetErrorCode() != 0 || !std::filesystem::exists(tmp)) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": could not write the PNG");
  }
  std::filesystem::rename(tmp, path);
}

Image read_png(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": no such image");
  vtkNew<vtkPNGReader> reader;
  if (!reader->CanReadFile(path.c_str())) throw InputError(path + ": not a PNG file");
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  int dims[3];
  data->GetDimensions(dims);
  const int channels = data->GetNumberOfScalarComponents();
  Image image;
  image.width = dims[0];
  image.height = dims[1];
  image.rgb.resize(static_cast<std::size_t>(dims[0]) * static_cast<std::size_t>(dims[1]) * 3);
  const auto* src = static_cast<const std::uint8_t*>(data->GetScalarPointer());
  for (int y = 0; y < dims[1]; ++y)
    for (int x = 0; x < dims[0]; ++x) {
      const std::size_t from = (static_cast<std::size_t>(dims[1] - 1 - y) * static_cast<std::size_t>(dims[0]) + static_cast<std::size_t>(x)) *
                               static_cast<std::size_t>(channels);
      const std::size_t to = (static_cast<std::size_t>(y) * static_cast<std::size_t>(dims[0]) + static_cast<std::size_t>(x)) * 3;
      for (int c = 0; c < 3; ++c)
        image.rgb[to + static_cast<std::size_t>(c)] = src[from + static_cast<std::size_t>(channels >= 3 ? c : 0)];
    }
  return image;
}

namespace {

// A band of text on the montage background (font size 0: half the band's height).
Image text_band(const std::string& text, int width, int height, int font_size = 0) {
  OffscreenContext context(width, height);
  VtkWindow window(context);
  vtkNew<vtkRenderer> renderer;
  renderer->SetBackground(0.08, 0.09, 0.11);
  vtkNew<vtkTextActor> label;
  label->SetInput(text.c_str());
  label->GetTextProperty()->SetFontSize(font_size > 0 ? font_size : std::max(10, height / 2));
  label->GetTextProperty()->SetColor(0.95, 0.95, 0.95);
  label->GetTextProperty()->SetJustificationToCentered();
  label->GetTextProperty()->SetVerticalJustificationToCentered();
  label->SetPosition(width / 2.0, height / 2.0);
  renderer->AddActor2D(label);
  window.window()->AddRenderer(renderer);
  return window.render();
}

}  // namespace

Image montage(const std::vector<Image>& tiles, int columns, const std::string& title) {
  if (tiles.empty() || columns <= 0) throw std::invalid_argument("montage: no tiles");
  const auto sized = std::find_if(tiles.begin(), tiles.end(), [](const Image& t) { return t.width > 0; });
  if (sized == tiles.end()) throw std::invalid_argument("montage: every tile is empty");
  const int tw = sized->width, th = sized->height;
  for (const auto& t : tiles)
    if ((t.width != tw || t.height != th) && t.width != 0)
      throw std::invalid_argument("montage: tiles of different sizes");
  const int rows = static_cast<int>((tiles.size() + static_cast<std::size_t>(columns) - 1) / static_cast<std::size_t>(columns));
  const int gap = 4, band = std::max(24, th / 8);
  Image out;
  out.width = columns * tw + (columns + 1) * gap;
  out.height = band + rows * th + (rows + 1) * gap;
  out.rgb.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height) * 3, 20);
  const Image head = text_band(title, out.width, band);
  std::copy(head.rgb.begin(), head.rgb.end(), out.rgb.begin());
  // an empty tile is a condition with nothing to show (a mode the shape lacks, a case that failed)
  const bool any_empty = std::any_of(tiles.begin(), tiles.end(), [](const Image& t) { return t.width == 0; });
  const Image not_available = any_empty ? text_band("n/a", tw, th, std::max(12, th / 8)) : Image{};
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    const Image& t = tiles[k].width == 0 ? not_available : tiles[k];
    const int x0 = gap + static_cast<int>(k % static_cast<std::size_t>(columns)) * (tw + gap);
    const int y0 = band + gap + static_cast<int>(k / static_cast<std::size_t>(columns)) * (th + gap);
    for (int y = 0; y < th; ++y)
      std::copy_n(t.rgb.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(tw) * 3, static_cast<std::size_t>(tw) * 3,
                  out.rgb.data() + (static_cast<std::size_t>(y0 + y) * static_cast<std::size_t>(out.width) + static_cast<std::size_t>(x0)) * 3);
  }
  return out;
}

}  // namespace agglo::render
