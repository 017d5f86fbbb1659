"""Variant ``loud_rep_att``: a variant made of existing behaviours, one entry and nothing else.

Rep-Att's selective attraction with the Repeller's broadcasting: every robot broadcasts
repulsion in every state, searching robots avoid it, and acquiring robots that see more than
c_m targets call for help.  ``--plugin examples/plugins/loud_rep_att.py --variant loud_rep_att``.
"""
from repatt_ros.core.plugins import Plugin
from repatt_ros.core.variants import Variant, VariantFlags

PLUGIN = Plugin(variants={
    "loud_rep_att": Variant(VariantFlags(repel=True, attract=True, repeller=True),
                            "every robot broadcasts repulsion; acquiring robots seeing over c_m call"),
})
