# cpmp: set-up, scenarios and tests. `make demo` and `make test` work on a fresh machine.
#
#   make demo                 set up, then run the glasshouse scenario end to end, draw it and summarise it
#   make test                 set up, then run the test suite (without the slow sweeps)
#   make phone                every stage of the phone scene for TASK into build/phone/
#   make phone JOINTS=7       the same with a generated 7-joint arm, into build/phone-7/
#   make phone TASK=call_b    another task of kb/phone.tasks.yaml (merge onward only)
#   make glasshouse           every stage of the glasshouse scene for water_and_light into build/glasshouse/
#   make glasshouse-pictures  its video, key frames, exploration and decomposition pictures
#   make glasshouse WORKERS=2 SAMPLING=adaptive SPACE=ef   explorer options (BUILD=dir to keep runs apart)
#   make cupboard             every stage of the cupboard (movable objects: pick and place, docs/movable.md), video included
#   make ur5                  every stage of the UR5 workcell (scenes/ur5, made by cpmp init) for read_papers
#   make ur5-scene            regenerate scenes/ur5's robot from example-robot-data into build/ur5-init/ (docs/robots.md)
#   make mutation             mutation testing of the core modules with mutmut (long: see docs/mutation.md)

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
CPMP := $(BIN)/cpmp
INSTALLED := $(VENV)/.installed

TASK ?= call_all
BUILD ?= build
BUDGET ?=
SEED ?= 1
# The explorer: SAMPLING=adaptive (IK-guided RRT), SPACE=ef (EF-Space), WORKERS=2 (modes side by side).
SAMPLING ?= uniform
SPACE ?= c
WORKERS ?= 1
# CLEARANCE=M: explore's --clearance in metres (empty: cpmp's default; decode takes the tree's).
CLEARANCE ?=
EXPLORE_OPTIONS = --sampling $(SAMPLING) --space $(SPACE) --workers $(WORKERS) $(if $(CLEARANCE),--clearance $(CLEARANCE))

ifdef JOINTS
PHONE_OUT := $(BUILD)/phone-$(JOINTS)
PHONE_SCENE := $(PHONE_OUT)/scene
else
PHONE_OUT := $(BUILD)/phone
PHONE_SCENE := scenes/phone
endif
# One exploration serves every task: merge, plan and decode go into a folder per task.
PHONE_TASK := $(PHONE_OUT)/$(TASK)

GLASSHOUSE_OUT := $(BUILD)/glasshouse
GLASSHOUSE_TASK ?= water_and_light
GLASSHOUSE_BUDGET ?= 10000
GH_TASK := $(GLASSHOUSE_OUT)/$(GLASSHOUSE_TASK)

# The cupboard: two movable objects, four placements and a sliding door (docs/movable.md).
CUPBOARD_OUT := $(BUILD)/cupboard
CUPBOARD_TASK ?= put_cup_away
CUPBOARD_BUDGET ?= 3000
CB_TASK := $(CUPBOARD_OUT)/$(CUPBOARD_TASK)

# The UR5 workcell: a mesh arm from example-robot-data; adaptive sampling finds its zones in a small budget.
UR5_OUT := $(BUILD)/ur5
UR5_TASK ?= read_papers
UR5_BUDGET ?= 3000
UR5_SAMPLING ?= adaptive
UR5_TASK_DIR := $(UR5_OUT)/$(UR5_TASK)

.PHONY: all demo test phone glasshouse glasshouse-pictures cupboard ur5 ur5-scene setup clean mutation
.DELETE_ON_ERROR:

all: demo

setup: $(INSTALLED)

$(INSTALLED): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@# graphviz's dot draws partition.png; without it partition writes partition.dot only.
	@command -v dot >/dev/null 2>&1 || [ "$$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq graphviz; } >/dev/null 2>&1 || true
	@command -v dot >/dev/null 2>&1 || echo "note: graphviz's dot is not installed: cpmp partition will draw no picture"
	@# cpmp render: MuJoCo renders offscreen with EGL (libEGL + Mesa), else with OSMesa (libosmesa6).
	@ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so' || [ "$$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1 || \
	  { apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgbm1 libgl1-mesa-dri libosmesa6; } >/dev/null 2>&1 || true
	@ldconfig -p 2>/dev/null | grep -q 'libEGL\.so\|libOSMesa\.so' || echo "note: neither libEGL nor libOSMesa is installed: cpmp render will fail (exit 7)"
	touch $@

# The slow sweeps (pytest -m slow: hundreds more random tasks against Fast Downward)
# are left to `.venv/bin/python -m pytest -q`. TEST_JOBS pytest workers (pytest-xdist), one per core
# of the 2-core machine this is sized for; a test file stays on one worker (its module fixtures are
# built once), the session's shared runs are built once for all workers (tests/conftest.py).
TEST_JOBS ?= 2
test: $(INSTALLED)
	$(BIN)/python -m pytest -q -m "not slow" -n $(TEST_JOBS) --dist loadfile --durations=15

# Mutation testing (not part of `make test`): mutmut mutates the core modules in a copy under mutants/
# and reruns, per mutant, the in-process tests that call the mutated function, among the module's own
# test files (MUTATION_TESTS_<module>: see tests/mutation_plugin.py). MUTATION_MODULES picks modules
# (e.g. MUTATION_MODULES="symbolic.kb pddl.formula"); MUTATION_JOBS mutants run side by side. The scores per module
# are printed at the end; docs/mutation.md keeps the last report.
MUTATION_MODULES ?= pddl.formula replay.smooth symbolic.kb symbolic.extract symbolic.merge planning.factored planning.plan replay.decode motion.mode_graph
MUTATION_JOBS ?= 2
MUTATION_TESTS_pddl.formula = test_formula.py,test_kb.py,test_merge.py,test_survivors.py
MUTATION_TESTS_symbolic.kb = test_kb.py,test_merge.py,test_survivors.py
MUTATION_TESTS_symbolic.merge = test_merge.py,test_survivors.py
MUTATION_TESTS_symbolic.extract = test_extract.py
MUTATION_TESTS_replay.smooth = test_survivors.py,test_decode.py
MUTATION_TESTS_planning.factored = test_factored.py,test_survivors.py
MUTATION_TESTS_planning.plan = test_plan.py,test_factored.py,test_survivors.py
MUTATION_TESTS_replay.decode = test_decode.py,test_survivors.py
MUTATION_TESTS_motion.mode_graph = test_mode_graph.py,test_extract.py,test_survivors.py
# MUTATION_SAMPLE=N checks only each module's fixed sample of N mutants (tests/mutation_scores.py), those
# not checked yet: what two shared cores manage in an hour (docs/mutation.md); empty: every mutant, again.
MUTATION_SAMPLE ?=
MUTATION_ENV = PYTHONPATH=$(CURDIR)/mutants:$(CURDIR)/mutants/tests
# A mutant may loop and grow a list without end (formula._tokenize stepping back): past this address
# space its tests fail with MemoryError (killed) instead of taking the machine's memory.
MUTATION_MEMORY_KB ?= 4500000
mutation: $(INSTALLED)
	$(BIN)/python -m pip install -q -e '.[test,mutation]'
	@# mutmut makes mutants/ on its first run; a sample needs the mutants' names, so make them first
	@[ -z "$(MUTATION_SAMPLE)" ] || [ -d mutants/cpmp_cli ] || $(MUTATION_ENV) $(BIN)/mutmut run --max-children 1 none-yet >/dev/null
	@# the mutated copy first on the path, also for child processes; mutation_plugin.py lives in tests/
	ulimit -v $(MUTATION_MEMORY_KB); $(foreach m,$(MUTATION_MODULES),{ names="$(if $(MUTATION_SAMPLE),$$($(BIN)/python tests/mutation_scores.py \
	  --names $(m) $(MUTATION_SAMPLE) | tr '\n' ' '),cpmp_cli.$(m).*)"; [ -z "$$names" ] || \
	  CPMP_MUTATION_TESTS=$(MUTATION_TESTS_$(m)) $(MUTATION_ENV) nice -n 10 \
	  $(BIN)/mutmut run --max-children $(MUTATION_JOBS) $$names; } && ) true
	$(BIN)/python tests/mutation_scores.py mutants $(if $(MUTATION_SAMPLE),--sample $(MUTATION_SAMPLE))

demo: glasshouse glasshouse-pictures
	@$(BIN)/python -m cpmp_cli.pictures.summary $(GLASSHOUSE_OUT) $(GH_TASK)

phone: $(PHONE_TASK)/replay.json $(PHONE_TASK)/partition.json

$(BUILD)/phone-%/scene/scene.yaml: scenes/phone/generate.py | $(INSTALLED)
	$(BIN)/python scenes/phone/generate.py --joints $* --out $(@D)

$(PHONE_OUT)/tree.npz: $(PHONE_SCENE)/scene.yaml $(wildcard $(PHONE_SCENE)/scene.xml) | $(INSTALLED)
	$(CPMP) explore $(PHONE_SCENE) --out $(PHONE_OUT) $(if $(BUDGET),--budget $(BUDGET)) --seed $(SEED) $(EXPLORE_OPTIONS)

$(PHONE_OUT)/kb_m.json: $(PHONE_OUT)/tree.npz
	$(CPMP) extract $< --out $(PHONE_OUT)

$(PHONE_TASK)/domain.pddl: $(PHONE_OUT)/kb_m.json kb/phone.yaml kb/phone.tasks.yaml
	$(CPMP) merge $< --kb kb/phone.yaml --task $(TASK) --out $(PHONE_TASK)

$(PHONE_TASK)/partition.json: $(PHONE_TASK)/domain.pddl
	$(CPMP) partition $< --out $(PHONE_TASK)

$(PHONE_TASK)/plan.txt: $(PHONE_TASK)/domain.pddl
	$(CPMP) plan $< --out $(PHONE_TASK)

$(PHONE_TASK)/replay.json: $(PHONE_TASK)/plan.txt
	$(CPMP) decode $< --scene $(PHONE_SCENE) --kb-m $(PHONE_OUT)/kb_m.json --out $(PHONE_TASK)

glasshouse: $(GH_TASK)/replay.json

$(GLASSHOUSE_OUT)/tree.npz: scenes/glasshouse/scene.yaml scenes/glasshouse/scene.xml | $(INSTALLED)
	$(CPMP) explore scenes/glasshouse --out $(GLASSHOUSE_OUT) --budget $(GLASSHOUSE_BUDGET) --seed $(SEED) $(EXPLORE_OPTIONS)

$(GLASSHOUSE_OUT)/kb_m.json: $(GLASSHOUSE_OUT)/tree.npz
	$(CPMP) extract $< --out $(GLASSHOUSE_OUT)

$(GH_TASK)/domain.pddl: $(GLASSHOUSE_OUT)/kb_m.json kb/glasshouse.yaml kb/glasshouse.tasks.yaml
	$(CPMP) merge $< --kb kb/glasshouse.yaml --task $(GLASSHOUSE_TASK) --out $(GH_TASK)

$(GH_TASK)/plan.txt: $(GH_TASK)/domain.pddl
	$(CPMP) plan $< --out $(GH_TASK)

$(GH_TASK)/replay.json: $(GH_TASK)/plan.txt
	$(CPMP) decode $< --scene scenes/glasshouse --kb-m $(GLASSHOUSE_OUT)/kb_m.json --out $(GH_TASK)

# Pictures of the glasshouse run: the replay (video at twice real time, key frames), the
# exploration with the decoded path, and the geometry-guided decomposition of the task.
glasshouse-pictures: $(GH_TASK)/replay.mp4 $(GLASSHOUSE_OUT)/exploration.png $(GH_TASK)/decomposition.png

# decode writes path.json together with replay.json; render writes keyframes.png with the video.
$(GH_TASK)/replay.mp4: $(GH_TASK)/replay.json
	$(CPMP) render $(GH_TASK)/path.json --scene scenes/glasshouse --out $(GH_TASK) --rate 2

$(GLASSHOUSE_OUT)/exploration.png: $(GH_TASK)/replay.json
	$(CPMP) picture exploration $(GLASSHOUSE_OUT)/tree.npz --scene scenes/glasshouse --path $(GH_TASK)/path.json --out $@

$(GH_TASK)/partition.json: $(GH_TASK)/domain.pddl $(GLASSHOUSE_OUT)/kb_m.json
	$(CPMP) partition $< --out $(GH_TASK) --places $(GLASSHOUSE_OUT)/kb_m.json

$(GH_TASK)/decomposition.png: $(GH_TASK)/partition.json
	$(CPMP) picture partition $< --out $@

cupboard: $(CB_TASK)/replay.mp4

$(CUPBOARD_OUT)/tree.npz: scenes/cupboard/scene.yaml scenes/cupboard/scene.xml | $(INSTALLED)
	$(CPMP) explore scenes/cupboard --out $(CUPBOARD_OUT) --budget $(CUPBOARD_BUDGET) --seed $(SEED) $(EXPLORE_OPTIONS)

$(CUPBOARD_OUT)/kb_m.json: $(CUPBOARD_OUT)/tree.npz
	$(CPMP) extract $< --out $(CUPBOARD_OUT)

$(CB_TASK)/domain.pddl: $(CUPBOARD_OUT)/kb_m.json kb/cupboard.yaml kb/cupboard.tasks.yaml
	$(CPMP) merge $< --kb kb/cupboard.yaml --task $(CUPBOARD_TASK) --out $(CB_TASK)

$(CB_TASK)/plan.txt: $(CB_TASK)/domain.pddl
	$(CPMP) plan $< --out $(CB_TASK)

$(CB_TASK)/replay.json: $(CB_TASK)/plan.txt
	$(CPMP) decode $< --scene scenes/cupboard --kb-m $(CUPBOARD_OUT)/kb_m.json --out $(CB_TASK)

$(CB_TASK)/replay.mp4: $(CB_TASK)/replay.json
	$(CPMP) render $(CB_TASK)/path.json --scene scenes/cupboard --out $(CB_TASK) --rate 2

ur5: $(UR5_TASK_DIR)/replay.json

$(UR5_OUT)/tree.npz: scenes/ur5/scene.yaml scenes/ur5/scene.xml | $(INSTALLED)
	$(CPMP) explore scenes/ur5 --out $(UR5_OUT) --budget $(UR5_BUDGET) --seed $(SEED) --sampling $(UR5_SAMPLING) --workers $(WORKERS) $(if $(CLEARANCE),--clearance $(CLEARANCE))

$(UR5_OUT)/kb_m.json: $(UR5_OUT)/tree.npz
	$(CPMP) extract $< --out $(UR5_OUT)

$(UR5_TASK_DIR)/domain.pddl: $(UR5_OUT)/kb_m.json kb/ur5.yaml kb/ur5.tasks.yaml
	$(CPMP) merge $< --kb kb/ur5.yaml --task $(UR5_TASK) --out $(UR5_TASK_DIR)

$(UR5_TASK_DIR)/plan.txt: $(UR5_TASK_DIR)/domain.pddl
	$(CPMP) plan $< --out $(UR5_TASK_DIR)

$(UR5_TASK_DIR)/replay.json: $(UR5_TASK_DIR)/plan.txt
	$(CPMP) decode $< --scene scenes/ur5 --kb-m $(UR5_OUT)/kb_m.json --out $(UR5_TASK_DIR)

# What `cpmp init` makes of the UR5 before the hand edits of scenes/ur5/README.md (compare with scenes/ur5/).
ur5-scene: | $(INSTALLED)
	$(CPMP) init "$$($(BIN)/python -c 'import mujoco, pathlib; print(pathlib.Path(mujoco.__file__).parents[1] / "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")')" --out $(BUILD)/ur5-init

clean:
	rm -rf $(BUILD)
