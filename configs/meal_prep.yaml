# A domain declared entirely in YAML: robot-assisted meal preparation (the paper's appendix,
# "Adapting E-MPC": cutting, stirring, plating). No plugin code; `empc run configs/meal_prep.yaml`.
domain:
  name: yaml
  options:
    name: meal_prep
    skills:
      cut: "Cut the vegetable into pieces"
      stir: "Stir the pot"
      plate: "Put the food on the plate"
    queries:
      mark_cut_line:            # hard, helps cutting
        q_d: 2
        q_rd: 2
        impact: 1.0
        assists: [cut]
        form: points
        prompt: "Draw where to cut"
      confirm_done:             # easy, helps stirring and plating
        q_d: 1
        q_rd: 1
        impact: 0.5
        assists: [stir, plate]
        form: yes_no
        prompt: "Does this look done?"
      pick_spice:               # easy, engagement-only
        q_d: 1
        q_rd: 1
        impact: 0.5
        form: choice
        prompt: "Which spice should go in next?"
        options: [pepper, paprika, cumin, none]
    confidence: {model: noisy_binary, tpr: 0.9, fpr: 0.1}
    p_success: {cut: 0.7, stir: 0.9, plate: 0.85}
    p_assisted: 1.0
    plan: [cut, cut, stir, cut, stir, plate, stir, plate, cut, plate]
policy:
  name: empc
user:
  g_des: 0.6
  tau_w: 0.5
seed: 2
