#include <gtest/gtest.h>
#include <iostream>
#include "dualstage_fixture.hpp"
#include "kestrel/dualstage/simulation.hpp"
using namespace kestrel::dualstage;
TEST(Scratch, Numbers) {
  const Design& d = kestrel::testing::dualstage_design();
  std::cout << "gamma_opt " << d.gamma_opt << " gamma " << d.gamma << "\nK\n" << d.K.leftCols(4) << "\n";
  for (auto comp : {Compensation::adaptive, Compensation::nominal_linear}) {
    ControllerOptions o; o.compensation = comp;
    const ControllerModel m = make_controller(d, o);
    std::cout << "rho " << m.spectral_radius << " fastest " << m.fastest_pole << "\n";
    for (auto id : {CaseId::case1, CaseId::case2, CaseId::case3, CaseId::experiment}) {
      Scenario s = make_scenario(id, d.nominal, 3.0);
      s.log_interval = 0;
      auto r = simulate(m, s);
      auto& mm = r.metrics;
      std::cout << to_string(id) << " div " << mm.diverged << " max " << mm.max_error_deg << " rms " << mm.rms_error_deg
                << " umy " << mm.max_umy << " uf " << mm.max_uf << " eta " << mm.max_eta << " th_y2 " << mm.final_estimates[kThetaY2]
                << " first " << mm.first_period_max_error_deg << " last " << mm.last_period_max_error_deg << " chk " << mm.coulomb_error_at_check << "\n";
    }
  }
}
