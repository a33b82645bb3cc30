// Line charts off screen: vtkChartXY in a vtkContextView renders through the same OSMesa
// context as the scenes, fonts and axes included, so plots need no other library.
#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotPoints.h>
#include <vtkRenderer.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "agglo/render.hpp"
#include "osmesa_context.hpp"
#include "vtk_window.hpp"

namespace agglo::render {

Image render_chart(const Chart& chart) {
  OffscreenContext context(chart.width, chart.height);
  VtkWindow window(context);
  vtkNew<vtkContextView> view;
  view->SetRenderWindow(window.window());
  view->GetRenderer()->SetBackground(1.0, 1.0, 1.0);
  vtkNew<vtkChartXY> xy;
  view->GetScene()->AddItem(xy);
  xy->SetTitle(chart.title);
  xy->GetTitleProperties()->SetFontSize(std::max(12, chart.height / 32));
  xy->GetAxis(vtkAxis::BOTTOM)->SetTitle(chart.x_label);
  xy->GetAxis(vtkAxis::LEFT)->SetTitle(chart.y_label);
  for (int a : {vtkAxis::BOTTOM, vtkAxis::LEFT}) {
    xy->GetAxis(a)->GetTitleProperties()->SetFontSize(std::max(11, chart.height / 40));
    xy->GetAxis(a)->GetLabelProperties()->SetFontSize(std::max(10, chart.height / 48));
  }
  // A log axis drawn by hand: VTK 9.1's log scale misplaces lines in vtkChartXY, so x is
  // plotted as log10(x) on a linear axis with ticks labelled 1-2-5 in the data's units.
  double lo = 1e300, hi = -1e300;
  if (chart.log_x) {
    for (const auto& line : chart.lines)
      for (double x : line.x)
        if (x > 0 && std::isfinite(x)) {
          lo = std::min(lo, x);
          hi = std::max(hi, x);
        }
    if (lo <= hi) {
      vtkNew<vtkDoubleArray> ticks;
      vtkNew<vtkStringArray> labels;
      for (int decade = static_cast<int>(std::floor(std::log10(lo))); decade <= static_cast<int>(std::ceil(std::log10(hi))); ++decade)
        for (double m : {1.0, 2.0, 5.0}) {
          const double v = m * std::pow(10.0, decade);
          if (v < lo / 1.5 || v > hi * 1.5) continue;
          ticks->InsertNextValue(std::log10(v));
          char text[32];
          std::snprintf(text, sizeof text, "%g", v);
          labels->InsertNextValue(text);
        }
      xy->GetAxis(vtkAxis::BOTTOM)->SetCustomTickPositions(ticks, labels);
      xy->GetAxis(vtkAxis::BOTTOM)->SetBehavior(vtkAxis::FIXED);
      xy->GetAxis(vtkAxis::BOTTOM)->SetRange(std::log10(lo / 1.2), std::log10(hi * 1.2));
    }
  }
  xy->SetShowLegend(chart.lines.size() > 1);
  xy->GetLegend()->GetLabelProperties()->SetFontSize(std::max(10, chart.height / 50));

  std::vector<vtkSmartPointer<vtkTable>> tables;  // alive until the render
  for (std::size_t k = 0; k < chart.lines.size(); ++k) {
    const Line& line = chart.lines[k];
    if (line.x.size() != line.y.size()) throw std::invalid_argument("chart \"" + chart.title + "\": line \"" + line.name + "\" has x and y of different lengths");
    auto table = vtkSmartPointer<vtkTable>::New();
    vtkNew<vtkDoubleArray> x, y;
    x->SetName("x");
    y->SetName(line.name.empty() ? "y" : line.name.c_str());
    for (std::size_t i = 0; i < line.x.size(); ++i) {
      if (!std::isfinite(line.x[i]) || !std::isfinite(line.y[i]) || (chart.log_x && line.x[i] <= 0)) continue;
      x->InsertNextValue(chart.log_x ? std::log10(line.x[i]) : line.x[i]);
      y->InsertNextValue(line.y[i]);
    }
    table->AddColumn(x);
    table->AddColumn(y);
    tables.push_back(table);
    // a line of one point is a marker (vtkContext2D refuses to paint a line of fewer than two)
    vtkPlot* plot = xy->AddPlot(x->GetNumberOfTuples() < 2 ? vtkChart::POINTS : vtkChart::LINE);
    plot->SetInputData(table, 0, 1);
    const auto c = palette_colour(k);
    plot->SetColor(c[0], c[1], c[2], 255);
    plot->SetWidth(2.0);
    if (line.points)
      if (auto* pp = vtkPlotPoints::SafeDownCast(plot)) pp->SetMarkerStyle(vtkPlotPoints::CIRCLE);
    // error bars: a vertical segment per point (VTK 9.1's vtkPlotPoints draws none), out of the legend
    if (!line.y_low.empty() || !line.y_high.empty()) {
      if (line.y_low.size() != line.x.size() || line.y_high.size() != line.x.size())
        throw std::invalid_argument("chart \"" + chart.title + "\": line \"" + line.name + "\" has error bars of another length than x");
      for (std::size_t i = 0; i < line.x.size(); ++i) {
        if (!std::isfinite(line.x[i]) || !std::isfinite(line.y_low[i]) || !std::isfinite(line.y_high[i]) ||
            (chart.log_x && line.x[i] <= 0))
          continue;
        auto bar = vtkSmartPointer<vtkTable>::New();
        vtkNew<vtkDoubleArray> bx, by;
        bx->SetName("x");
        by->SetName("error");
        const double xi = (chart.log_x ? std::log10(line.x[i]) : line.x[i]) + line.bar_offset;
        bx->InsertNextValue(xi);
        bx->InsertNextValue(xi);
        by->InsertNextValue(line.y_low[i]);
        by->InsertNextValue(line.y_high[i]);
        bar->AddColumn(bx);
        bar->AddColumn(by);
        tables.push_back(bar);
        vtkPlot* segment = xy->AddPlot(vtkChart::LINE);
        segment->SetInputData(bar, 0, 1);
        segment->SetColor(c[0], c[1], c[2], 255);
        segment->SetWidth(1.5);
        segment->SetLegendVisibility(false);
      }
    }
  }
  return window.render();
}

}  // namespace agglo::render
