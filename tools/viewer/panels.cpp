// SPDX-License-Identifier: Apache-2.0
#include "panels.h"

#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "errors.h"

namespace bt::view {
namespace {

void check_vk(VkResult r) {
  if (r != VK_SUCCESS) throw Error("bt-view: Vulkan error " + std::to_string(int(r)) + " in the panels");
}

// The table a set of control points stands for: 256 entries, linear between points.
std::vector<glm::vec4> table_of(std::vector<std::pair<float, glm::vec4>> pts) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<glm::vec4> t(256);
  for (size_t i = 0; i < t.size(); ++i) {
    const float x = float(i) / float(t.size() - 1);
    if (x <= pts.front().first) t[i] = pts.front().second;
    else if (x >= pts.back().first) t[i] = pts.back().second;
    else
      for (size_t k = 0; k + 1 < pts.size(); ++k)
        if (x <= pts[k + 1].first) {
          const float span = std::max(pts[k + 1].first - pts[k].first, 1e-6f);
          t[i] = glm::mix(pts[k].second, pts[k + 1].second, (x - pts[k].first) / span);
          break;
        }
  }
  return t;
}

glm::vec4 table_at(const std::vector<glm::vec4>& t, float x) {
  const float f = std::clamp(x, 0.0f, 1.0f) * float(t.size() - 1);
  const size_t i = std::min(size_t(f), t.size() - 1), j = std::min(i + 1, t.size() - 1);
  return glm::mix(t[i], t[j], f - float(i));
}

const float kLod[] = {0, 1, 2, 4, 8};

}  // namespace

Panels::Panels(GLFWwindow* window, Presenter& presenter) : presenter_(presenter) {
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the user's files
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForVulkan(window, true);  // chains to the viewer's own callbacks
  const Presenter::Handles h = presenter.overlay_handles();
  ImGui_ImplVulkan_InitInfo ii{};
  ii.Instance = h.instance;
  ii.PhysicalDevice = h.physical;
  ii.Device = h.device;
  ii.QueueFamily = h.family;
  ii.Queue = h.queue;
  ii.DescriptorPool = h.descriptors;
  ii.MinImageCount = 2;
  ii.ImageCount = h.image_count;
  ii.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  ii.CheckVkResultFn = check_vk;
  if (!ImGui_ImplVulkan_Init(&ii, h.render_pass)) throw Error("bt-view: the panels' Vulkan backend did not start");
  presenter.submit_once([](VkCommandBuffer cb) { ImGui_ImplVulkan_CreateFontsTexture(cb); });
  ImGui_ImplVulkan_DestroyFontUploadObjects();
}

Panels::~Panels() {
  presenter_.wait_idle();
  ImGui_ImplVulkan_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
}

bool Panels::wants_mouse() const { return visible && ImGui::GetIO().WantCaptureMouse; }
bool Panels::wants_keyboard() const { return visible && ImGui::GetIO().WantCaptureKeyboard; }

void Panels::draw(VkCommandBuffer cb) {
  if (ImDrawData* d = ImGui::GetDrawData()) ImGui_ImplVulkan_RenderDrawData(d, cb);
}

void Panels::build(PanelState& s) {
  ImGui_ImplVulkan_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  if (visible) {
    Scene& sc = *s.scene;
    RenderParams& p = sc.params;
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(320, 0), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowBgAlpha(0.75f);
    ImGui::Begin("Bricktree (F1 hides)");
    ImGui::TextWrapped("%s", s.hud.c_str());
    for (const std::string& e : s.errors)
      ImGui::TextColored(ImVec4(1.0f, 0.35f, 0.3f, 1.0f), "%s (shown at its parent's values)", e.c_str());
    if (s.build_progress >= 0) ImGui::ProgressBar(s.build_progress, ImVec2(-1, 0), "building the forest");
    int mode = int(p.mode);
    const char* modes[] = {"direct volume rendering", "maximum intensity", "isosurface"};
    if (ImGui::Combo("mode", &mode, modes, 3)) p.mode = RenderMode(mode);
    if (p.mode == RenderMode::Iso) ImGui::SliderFloat("iso-value", &p.iso_value, sc.tf.lo, sc.tf.hi);
    if (!s.tf_choices.empty()) {
      int& pick = tf_pick_;
      const char* label = pick >= 0 ? s.tf_choices[size_t(pick)].c_str() : "(choose)";
      if (ImGui::BeginCombo("transfer function", std::filesystem::path(label).filename().string().c_str())) {
        for (size_t i = 0; i < s.tf_choices.size(); ++i)
          if (ImGui::Selectable(std::filesystem::path(s.tf_choices[i]).filename().string().c_str(), int(i) == pick)) {
            pick = int(i);
            *s.base_tf = load_transfer_function(s.tf_choices[i]);
            resolve_window(*s.base_tf, s.meta);
            s.tf_changed = true;
          }
        ImGui::EndCombo();
      }
    }
    float window[2] = {s.base_tf->lo, s.base_tf->hi};
    const float range = float(s.meta.value_max - s.meta.value_min);
    if (ImGui::DragFloat2("window", window, std::max(range, 1e-6f) / 500.0f) && window[0] < window[1]) {
      s.base_tf->lo = window[0];
      s.base_tf->hi = window[1];
      s.tf_changed = true;
    }
    s.tf_changed |= ImGui::SliderFloat("opacity", s.opacity, 0.01f, 100.0f, "%.2f", ImGuiSliderFlags_Logarithmic);
    ImGui::SliderFloat("step (voxels)", &p.step, 0.125f, 4.0f, "%.3f", ImGuiSliderFlags_Logarithmic);
    int lod = 0;
    while (lod < 4 && kLod[lod] < p.lod_pixels) ++lod;
    const char* lods[] = {"off", "1 px", "2 px", "4 px", "8 px"};
    if (ImGui::Combo("level of detail", &lod, lods, 5)) p.lod_pixels = kLod[lod];
    ImGui::Checkbox("shading", &p.shading.enabled);
    ImGui::SameLine();
    ImGui::Checkbox("empty-space skipping", &p.culling);
    int gradient = int(p.shading.gradient);
    const char* gradients[] = {"central differences", "forward differences", "analytic (no fetches)"};
    if (ImGui::Combo("gradient", &gradient, gradients, 3)) p.shading.gradient = Gradient(gradient);
    // The adaptive step's tolerance (SEMANTICS.md): 0 is the fixed step.
    ImGui::SliderFloat("adaptive step", &p.adaptive, 0.0f, 0.5f, p.adaptive > 0 ? "%.3f" : "off");
    const vk::Strategy order[] = {vk::Strategy::Level, vk::Strategy::Brick, vk::Strategy::Tree};
    int strat = int(std::find(std::begin(order), std::end(order), *s.strategy) - std::begin(order));
    const char* strategies[] = {"by level", "by brick", "by tree"};
    if (ImGui::Combo("streaming", &strat, strategies, 3)) {
      *s.strategy = order[strat];
      s.strategy_changed = true;
    }
    if (ImGui::Checkbox("crop", &p.crop.enabled) && p.crop.enabled && p.crop.hi == p.crop.lo) {
      p.crop.lo = glm::vec3(0.0f);
      p.crop.hi = glm::vec3(float(s.meta.dims[0] - 1), float(s.meta.dims[1] - 1), float(s.meta.dims[2] - 1));
    }
    if (p.crop.enabled) {
      ImGui::SameLine();
      ImGui::Checkbox("inverted", &p.crop.invert);
      const float hi = float(std::max({s.meta.dims[0], s.meta.dims[1], s.meta.dims[2]}) - 1);
      ImGui::DragFloat3("crop from", &p.crop.lo.x, 0.5f, 0.0f, hi, "%.0f");
      ImGui::DragFloat3("crop to", &p.crop.hi.x, 0.5f, 0.0f, hi, "%.0f");
      p.crop.hi = glm::max(p.crop.hi, p.crop.lo);
    }
    if (ImGui::CollapsingHeader("transfer-function editor")) tf_editor(s);
    ImGui::End();
  }
  ImGui::Render();
}

void Panels::tf_editor(PanelState& s) {
  TransferFunction& tf = *s.base_tf;
  if (points_.empty() || points_from_ != tf.table) {  // replaced from outside: sample it anew
    points_.clear();
    for (int i = 0; i < 6; ++i) {
      const float x = float(i) / 5.0f;
      points_.emplace_back(x, table_at(tf.table, x));
    }
  }
  // The TF over its window: colour on top, opacity as a curve below.
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 at = ImGui::GetCursorScreenPos();
  const float w = ImGui::GetContentRegionAvail().x, h = 40;
  const std::vector<glm::vec4>& t = tf.table;
  for (int i = 0; i < 64; ++i) {
    const glm::vec4 c = table_at(t, float(i) / 63.0f);
    dl->AddRectFilled(ImVec2(at.x + w * float(i) / 64.0f, at.y), ImVec2(at.x + w * float(i + 1) / 64.0f, at.y + h / 2),
                      ImGui::ColorConvertFloat4ToU32(ImVec4(c.r, c.g, c.b, 1)));
    const float a0 = table_at(t, float(i) / 64.0f).a, a1 = table_at(t, float(i + 1) / 64.0f).a;
    dl->AddLine(ImVec2(at.x + w * float(i) / 64.0f, at.y + h - a0 * h / 2),
                ImVec2(at.x + w * float(i + 1) / 64.0f, at.y + h - a1 * h / 2), IM_COL32(255, 255, 255, 255));
  }
  ImGui::Dummy(ImVec2(w, h));
  bool changed = false;
  int remove = -1;
  for (size_t i = 0; i < points_.size(); ++i) {
    ImGui::PushID(int(i));
    ImGui::SetNextItemWidth(60);
    changed |= ImGui::DragFloat("##x", &points_[i].first, 0.005f, 0.0f, 1.0f, "%.2f");
    ImGui::SameLine();
    changed |= ImGui::ColorEdit4("##c", &points_[i].second.r, ImGuiColorEditFlags_NoInputs | ImGuiColorEditFlags_AlphaBar);
    ImGui::SameLine();
    ImGui::SetNextItemWidth(100);
    changed |= ImGui::SliderFloat("opacity", &points_[i].second.a, 0.0f, 1.0f, "%.3f", ImGuiSliderFlags_Logarithmic);
    if (points_.size() > 2) {
      ImGui::SameLine();
      if (ImGui::SmallButton("x")) remove = int(i);
    }
    ImGui::PopID();
  }
  if (remove >= 0) {
    points_.erase(points_.begin() + remove);
    changed = true;
  }
  if (ImGui::SmallButton("add a point")) {
    points_.emplace_back(0.5f, table_at(tf.table, 0.5f));
    changed = true;
  }
  if (changed) {
    tf.table = table_of(points_);
    s.tf_changed = true;
  }
  points_from_ = tf.table;
}

}  // namespace bt::view
