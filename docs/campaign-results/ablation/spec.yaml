# Ablation of the paper controller on the comparative crosswind leg (docs/controller.md): each
# part of the method switched off in turn, seeds 1-10, with the baseline alongside. The paper's
# metrics of Eq. (53) over 65-200 s (MAS, MAR, MAI, MTV) per variant, mean and spread:
#   python -m tools.campaign missions/campaigns/ablation.yaml --out runs/ablation
#   python -m tools.campaign report runs/ablation      (the "Per parameter set" table)
name: ablation
description: Paper controller variants and the baseline, comparative crosswind leg, seeds 1-10.
scenarios: [../paper_comparative_crosswind.yaml]
controllers: [paper, baseline]
seeds: {start: 1, stop: 10, step: 1}
overrides:
  list:
    - {}
    - {gains.paper.fuzzy_enabled: false}
    - {gains.paper.gamma_u: 0.0, gains.paper.gamma_r: 0.0}
    - {gains.paper.sigma_u: 0.05}
    - {gains.paper.online_gains: false}
    - {gains.paper.awa_roll_height: 0.0}
    - {gains.paper.k_un: 0.0, gains.paper.k_rn: 0.0}
    - {gains.paper.fuzzy_enabled: false, gains.paper.gamma_u: 0.0, gains.paper.gamma_r: 0.0, gains.paper.k_un: 0.0, gains.paper.k_rn: 0.0}
