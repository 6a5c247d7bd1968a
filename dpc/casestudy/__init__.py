"""The thesis's case study: two robots coupled by a virtual spring, as linear
carts (chapter 6) or as the E-PUCK replica in its laboratory (chapter 7).

Owns: every parameter and thesis constant (:mod:`.params`), the carts on a
spring graph (:mod:`.carts`) and the carts as plants (:mod:`.plants`,
registry names ``discrete``, ``continuous`` and ``nonlinear``), the carts as the DPC model
(:mod:`.model`) and the design settings of the thesis and of the robust study
(:mod:`.designs`), the E-PUCK replica (:mod:`.epuck`), UWB (:mod:`.uwb`), the
laboratory (:mod:`.lab`), the open-loop identification of w
(:mod:`.openloop`) and the nonlinear/linear comparison
(:mod:`.model_comparison`).

May import: ``netsim`` and ``dpc.mpc``; never ``dpc.plugin``.
"""
