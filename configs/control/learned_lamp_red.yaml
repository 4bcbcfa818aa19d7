# An arm of issue 13 (session 23, built, not driven): learned.yaml whose lamp release needs the red hold to have
# seen a lit red lamp in the focus view first (traffic.lamp_red_first): in the lamp arm's town_short run a car
# standing in a queue 23 m before a red line read another head's green lamp (seen edge-on) as lit.
extends: learned_session24
traffic:
  lamp_red_first: true
