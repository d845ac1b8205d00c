#include "apps/run_outputs.hpp"

#include "core/output_file.hpp"
#include "graph/tags/atm_estimator.hpp"

namespace fmc {

RunOutputs::RunOutputs(const std::string& out, bool resuming)
    : world(out + "/trajectory.tum", resuming),
      out_(out),
      svio_(out + "/svio.tum", resuming),
      atm_(out + "/atm.tum", resuming),
      svio_cov_(open_output(out + "/svio.cov", resuming)),
      atm_cov_(open_output(out + "/atm.cov", resuming)),
      frame_log_(out + "/frames.csv", resuming),
      atm_csv_(open_output(out + "/atm.csv", resuming)) {
  if (!resuming)
    atm_csv_ << "t_s,verdict,estimator,bundle,tags,corners,cameras,unknown_ids,"
                "stereo_difference_m,stereo_scale,ambiguity_ratio,position_sigma_m,search,"
                "atm_ms,frame_ms\n";
}

void RunOutputs::write(const AtmMeasurement& m, const PipelineOutput& result) {
  if (m.accepted()) {
    atm_.write(m.t, m.T_world_body);
    if (m.has_covariance) {
      write_covariance_line(atm_cov_, m.t, atm_fix_covariance(m));
      check_output(atm_cov_, out_ + "/atm.cov");
    }
  }
  atm_csv_ << format_seconds(m.t) << ',' << to_string(m.verdict) << ',' << to_string(m.estimator)
           << ',' << m.bundle << ',' << m.tags_used << ',' << m.corners_used << ','
           << m.cameras_used << ',' << m.unknown_ids << ',' << m.stereo_difference_m << ','
           << m.stereo_scale << ',' << m.ambiguity_ratio << ',' << m.position_sigma_m << ','
           << result.atm_search << ',' << result.atm_ms << ',' << result.event_ms << '\n';
  check_output(atm_csv_, out_ + "/atm.csv");
}

void RunOutputs::write(const SvioEstimate& e) {
  svio_.write(e.t, e.state.T_IR_imu);
  write_covariance_line(svio_cov_, e.t, e.relative_covariance);
  check_output(svio_cov_, out_ + "/svio.cov");
  frame_log_.write(e);
}

void RunOutputs::finish() {
  check_output(svio_cov_, out_ + "/svio.cov");
  check_output(atm_cov_, out_ + "/atm.cov");
  check_output(atm_csv_, out_ + "/atm.csv");
  frame_log_.flush();
}

}  // namespace fmc
