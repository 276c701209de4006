#!/usr/bin/env python3
"""Writes a small, still consistent copy of a large .eaf file, as a fuzzing seed:
    shrink_eaf.py IN.eaf OUT.eaf [ANNOTATIONS_PER_TIER]
Keeps the header, every linguistic type, vocabulary, language, constraint and external
reference, every tier, and of each tier the first ANNOTATIONS_PER_TIER (default 4) annotations
whose parent annotation (for reference annotations) was kept, with the time slots they use.
Used by scripts/fuzz.sh for ELAN's sample (2.4 MB; the fuzzers take inputs of up to 64 KB)."""
import sys
import xml.etree.ElementTree as ET


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    per_tier = int(sys.argv[3]) if len(sys.argv) == 4 else 4
    tree = ET.parse(sys.argv[1])
    root = tree.getroot()
    kept, slots = set(), set()
    # Parents come before their children in ELAN's files only by chance: repeat until stable.
    tiers = root.findall("TIER")
    chosen = {id(t): [] for t in tiers}
    for _ in range(8):
        changed = False
        for tier in tiers:
            for ann in tier.findall("ANNOTATION"):
                if len(chosen[id(tier)]) >= per_tier:
                    break
                inner = ann[0]
                aid = inner.get("ANNOTATION_ID")
                if aid in kept:
                    continue
                if inner.tag == "REF_ANNOTATION":
                    if inner.get("ANNOTATION_REF") not in kept:
                        continue
                    prev = inner.get("PREVIOUS_ANNOTATION")
                    if prev and prev not in kept:
                        continue
                kept.add(aid)
                chosen[id(tier)].append(ann)
                changed = True
        if not changed:
            break
    for tier in tiers:
        for ann in list(tier):
            if ann.tag == "ANNOTATION" and all(ann is not c for c in chosen[id(tier)]):
                tier.remove(ann)
        for ann in chosen[id(tier)]:
            inner = ann[0]
            if inner.tag == "ALIGNABLE_ANNOTATION":
                slots.update((inner.get("TIME_SLOT_REF1"), inner.get("TIME_SLOT_REF2")))
    order = root.find("TIME_ORDER")
    if order is not None:
        for ts in list(order):
            if ts.get("TIME_SLOT_ID") not in slots:
                order.remove(ts)
    tree.write(sys.argv[2], encoding="UTF-8", xml_declaration=True)


if __name__ == "__main__":
    main()
