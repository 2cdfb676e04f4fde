# Broken versions of src/poi_chain/poi_chain/contract/strobel.vy, each one text replacement
# (`old` must occur exactly once in the source). test/poi_chain/test_contract_mutants.py compiles each
# and shows that the hand-worked table of test/poi_chain/test_contract_rules_table.py fails on it.
# Not listed, because no input tells them from the contract (equivalent; docs/testing.md):
# DMMD's last `return own` -> `return WHITE` (two draws and a registered robot's own colour
# never tie), and DMMD not counting the own colour (on a 1-1 split `return own` gives it).
- id: dc-adopts-on-equal-quality
  old: "    if (sampled >> 8) > quality:"
  new: "    if (sampled >> 8) >= quality:"
- id: dc-never-adopts
  old: "    if (sampled >> 8) > quality:"
  new: "    if (sampled >> 8) > quality + QUALITY_SCALE:"
- id: vote-pick-inverted
  old: "    if self._rand(seed, 2) % 2 == 1:"
  new: "    if self._rand(seed, 2) % 2 == 0:"
- id: dmmd-majority-inverted
  old: "        if whites > blacks:\n            return WHITE"
  new: "        if whites < blacks:\n            return WHITE"
- id: no-votes-gives-white
  old: "        return own          # nothing to sample: keep the current opinion"
  new: "        return WHITE"
- id: dmvd-always-first-draw
  old: "    if rule == RULE_DMVD:\n        return convert(sampled & 255, uint8)"
  new: "    if rule == RULE_DMVD:\n        return c1"
- id: stable-block-one-late
  old: "        return block.number - BLOCK_DELAY"
  new: "        return block.number - BLOCK_DELAY + 1"
- id: outdated-bound-off-by-one
  old: "    elif block.number >= MAX_AGE and stable_block <= block.number - MAX_AGE:"
  new: "    elif block.number >= MAX_AGE and stable_block < block.number - MAX_AGE:"
- id: wrong-colour-not-checked
  old: "    elif a != opinion:\n        code = REJECT_WRONG_COLOUR"
  new: "    elif a != opinion and False:\n        code = REJECT_WRONG_COLOUR"
- id: registration-twice-allowed
  old: "    elif self._registered(robot):\n        code = REJECT_ALREADY_REGISTERED"
  new: "    elif False:\n        code = REJECT_ALREADY_REGISTERED"
- id: contingent-off-by-one
  old: "    elif self.contingent_used[msg.sender][stable_block] >= CONTINGENT:"
  new: "    elif self.contingent_used[msg.sender][stable_block] > CONTINGENT:"
- id: byzantine-check-after-input-check
  old: "    if st & FLAG_BYZANTINE != 0:\n        code = REJECT_BYZANTINE\n    elif (opinion != WHITE and opinion != BLACK) or quality > QUALITY_SCALE:\n        code = REJECT_BAD_INPUT"
  new: "    if (opinion != WHITE and opinion != BLACK) or quality > QUALITY_SCALE:\n        code = REJECT_BAD_INPUT\n    elif st & FLAG_BYZANTINE != 0:\n        code = REJECT_BYZANTINE"
