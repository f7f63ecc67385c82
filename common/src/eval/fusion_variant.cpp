#include "semmap/eval/fusion_variant.h"

#include <algorithm>
#include <limits>

#include "semmap/core/strings.h"

namespace semmap {

MapOptions FusionVariant::applyTo(MapOptions base) const {
  base.update_rule = rule;
  base.observation_mode = model;
  base.evidence_cap = evidence_cap;
  base.voxel_prior = voxel_prior;
  return base;
}

Result<FusionVariant> parseFusionVariant(const std::string& text) {
  FusionVariant v;
  v.name = text;
  std::vector<std::string> parts;
  for (const std::string& part : split(text, ':')) {
    if (part.rfind("cap=", 0) == 0) {
      SEMMAP_ASSIGN_OR_RETURN(const long long cap, parseInt(part.substr(4), "--variants cap"));
      v.evidence_cap = static_cast<int>(std::clamp<long long>(cap, std::numeric_limits<int>::min(),
                                                              std::numeric_limits<int>::max()));
    } else if (part.rfind("prior=", 0) == 0) {
      const auto prior = parseVoxelPrior(part.substr(6));
      if (!prior)
        return invalidArgumentError("--variants: '" + part +
                                    "' is not prior=uniform or prior=labeller");
      v.voxel_prior = *prior;
    } else {
      parts.push_back(part);
    }
  }
  if (parts.size() != 2 && parts.size() != 4) {
    return invalidArgumentError("--variants: '" + text + "' is not " + kFusionVariantForm);
  }
  const auto rule = parseUpdateRule(parts[0]);
  if (!rule)
    return invalidArgumentError("--variants: '" + parts[0] +
                                "' is not an update rule (proper, thesis)");
  const auto model = parseObservationMode(parts[1]);
  if (!model) {
    return invalidArgumentError("--variants: '" + parts[1] +
                                "' is not an observation model (independent, average)");
  }
  v.rule = *rule;
  v.model = *model;
  if (parts.size() == 4) {
    SEMMAP_ASSIGN_OR_RETURN(const double mm, parseDouble(parts[2], "--variants pose noise mm"));
    SEMMAP_ASSIGN_OR_RETURN(const double deg,
                            parseDouble(parts[3], "--variants pose noise degrees"));
    if (!(mm >= 0.0 && mm <= 1000.0) || !(deg >= 0.0 && deg <= 90.0)) {
      return invalidArgumentError("--variants: pose noise " + parts[2] + " mm, " + parts[3] +
                                  " deg is not in [0, 1000] mm × [0, 90] deg");
    }
    v.pose_noise.sigma_m = mm * 1e-3;
    v.pose_noise.sigma_deg = deg;
  }
  return v;
}

Result<std::vector<FusionVariant>> parseFusionVariants(std::string_view list) {
  std::vector<FusionVariant> variants;
  for (const std::string& text : split(list, ',')) {
    SEMMAP_ASSIGN_OR_RETURN(FusionVariant v, parseFusionVariant(std::string(trim(text))));
    variants.push_back(std::move(v));
  }
  if (variants.empty()) return invalidArgumentError("--variants: none given");
  return variants;
}

}  // namespace semmap
